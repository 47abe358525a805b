//! The RAM the firmware proof (tests/firmware) needs besides its 584 bytes of statics: its
//! state lives on the stack, so its size is the budget (sizes on the host, where usize is
//! twice the Cortex-M's: an upper bound). Goal of issue 9: ≤ 16 KiB.

use relais_supply_fsm::Supervisor;

#[test]
fn the_assistance_chain_state_fits_in_16_kib() {
    let sizes = [
        (
            "relais_mti::Decoder",
            core::mem::size_of::<relais_mti::Decoder>(),
        ),
        (
            "relais_nmea::Framer<160>",
            core::mem::size_of::<relais_nmea::Framer<160>>(),
        ),
        (
            "relais_nmea::FixAssembler",
            core::mem::size_of::<relais_nmea::FixAssembler>(),
        ),
        (
            "relais_supply_fsm::Supervisor",
            core::mem::size_of::<Supervisor>(),
        ),
        ("receive chunk", 256),
    ];
    let total: usize = sizes.iter().map(|s| s.1).sum();
    for (name, size) in sizes {
        eprintln!("{name}: {size} B");
    }
    eprintln!("total: {total} B");
    assert!(total <= 16 * 1024, "{total} B");
}
