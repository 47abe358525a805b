//! Milliseconds per rendered frame of the default scenario (one core):
//! `cargo run --release -p relais-sim --example render_time`.

use relais_sim::{Scenario, World};
use std::time::Instant;

fn main() -> Result<(), relais_sim::SimError> {
    let mut world = World::new(Scenario::default_with(2010, 60.0)?)?;
    let mut img = vec![0u8; 768 * 576];
    for (name, frames) in [
        ("plain frames", (0..600).step_by(20).collect::<Vec<_>>()),
        ("total occlusion", (190..230).step_by(4).collect()),
        ("motion blur", (390..402).collect()),
    ] {
        let start = Instant::now();
        for &k in &frames {
            world.render(k, &mut img);
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / frames.len() as f64;
        println!("{name}: {ms:.1} ms per frame ({} frames)", frames.len());
    }
    Ok(())
}
