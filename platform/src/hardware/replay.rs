//! Replay: a recorded session's raw inputs fed back to the flight software, so new flight
//! software can be re-run on old data. The outputs it writes are kept for comparison with the
//! recorded ones; they move nothing.

use super::{Hardware, HardwareError, RawInputs, RawOutputs, RigDescription, RigKind};

pub struct ReplayRig {
    inputs: Vec<RawInputs>,
    next: usize,
    period_s: f64,
    /// What the flight software wrote, one per tick.
    pub written: Vec<RawOutputs>,
}

impl ReplayRig {
    /// Replays `inputs` (in recorded order) at the recording's control period.
    pub fn new(inputs: Vec<RawInputs>, period_s: f64) -> ReplayRig {
        let n = inputs.len();
        ReplayRig { inputs, next: 0, period_s, written: Vec::with_capacity(n) }
    }

    pub fn remaining(&self) -> usize {
        self.inputs.len() - self.next
    }
}

impl Hardware for ReplayRig {
    fn read(&mut self) -> Result<RawInputs, HardwareError> {
        let r = self.inputs.get(self.next).copied().ok_or(HardwareError::EndOfRecording { ticks: self.next as u64 })?;
        self.next += 1;
        Ok(r)
    }

    fn write(&mut self, out: &RawOutputs) -> Result<(), HardwareError> {
        self.written.push(*out);
        Ok(())
    }

    /// Nothing moves on replay: safe outputs need no action.
    fn safe(&mut self) -> Result<(), HardwareError> {
        Ok(())
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn describe(&self) -> RigDescription {
        RigDescription { kind: RigKind::Replay, name: "recorded inputs".into() }
    }
}
