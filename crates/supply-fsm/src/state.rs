//! States and transitions of SPEC §5.3 (thesis Fig. 5.6).

/// The four states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum State {
    /// Waiting for the semi-automatic initialisation (the user aligns the wireframe).
    Initialisation,
    /// Vision poses are valid and used.
    VisionDominant,
    /// The corrected assistance pose (GPS + IMU) is used.
    AssistDominant,
    /// Automatic re-initialisation is being attempted (the assistance pose is used
    /// meanwhile).
    Reinitialisation,
}

impl State {
    /// Name for reports.
    pub const fn name(self) -> &'static str {
        match self {
            State::Initialisation => "initialisation",
            State::VisionDominant => "vision",
            State::AssistDominant => "assistance",
            State::Reinitialisation => "reinitialisation",
        }
    }
}

/// The transitions, numbered as in the thesis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Transition {
    /// (1) Initialisation → VisionDominant: the semi-automatic init is validated.
    InitValidated,
    /// (2) VisionDominant → AssistDominant: a vision pose fails validation.
    VisionRejected,
    /// (3) AssistDominant → Reinitialisation: the delay has passed.
    DelayElapsed,
    /// (4) Reinitialisation → VisionDominant: re-initialisation succeeded.
    ReinitSucceeded,
    /// (5), (6) any state → Initialisation: the user asks for it.
    UserRequest,
    /// (7) Reinitialisation → Initialisation: re-initialisation kept failing.
    ReinitFailed,
}

impl Transition {
    /// The thesis's number ((5) and (6) share [`Transition::UserRequest`]; 5 is returned).
    pub const fn number(self) -> u8 {
        match self {
            Transition::InitValidated => 1,
            Transition::VisionRejected => 2,
            Transition::DelayElapsed => 3,
            Transition::ReinitSucceeded => 4,
            Transition::UserRequest => 5,
            Transition::ReinitFailed => 7,
        }
    }

    /// Whether the diagram has this transition from `from` to `to`.
    pub const fn allowed(self, from: State, to: State) -> bool {
        use State::*;
        matches!(
            (self, from, to),
            (Transition::InitValidated, Initialisation, VisionDominant)
                | (Transition::VisionRejected, VisionDominant, AssistDominant)
                | (Transition::DelayElapsed, AssistDominant, Reinitialisation)
                | (
                    Transition::ReinitSucceeded,
                    Reinitialisation,
                    VisionDominant
                )
                | (Transition::UserRequest, _, Initialisation)
                | (Transition::ReinitFailed, Reinitialisation, Initialisation)
        )
    }

    /// Name for reports.
    pub const fn name(self) -> &'static str {
        match self {
            Transition::InitValidated => "init_validated",
            Transition::VisionRejected => "vision_rejected",
            Transition::DelayElapsed => "delay_elapsed",
            Transition::ReinitSucceeded => "reinit_succeeded",
            Transition::UserRequest => "user_request",
            Transition::ReinitFailed => "reinit_failed",
        }
    }
}
