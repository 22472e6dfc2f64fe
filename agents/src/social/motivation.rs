//! Motivation: two drives in 0..=1 — to help others and to persist with the
//! current action. Excitatory messages raise a drive, inhibitory ones lower it,
//! and every tick it decays back toward its baseline. Behaviour follows: a robot
//! whose drive to persist is low stops its action; one whose drive to help is low
//! refuses calls and requests; one whose drive to help is high puts down what it
//! carries to help.

use cell_shared::config::MotivationConfig;
use cell_shared::frames::Drive;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motivation {
    pub help: f64,
    pub persist: f64,
    config: MotivationConfig,
}

impl Motivation {
    pub fn new(config: MotivationConfig) -> Self {
        Self {
            help: config.baseline,
            persist: config.baseline,
            config,
        }
    }

    fn drive(&mut self, d: Drive) -> &mut f64 {
        match d {
            Drive::Help => &mut self.help,
            Drive::Persist => &mut self.persist,
        }
    }

    /// An excitatory message, `strength` times the configured rise.
    pub fn excite(&mut self, d: Drive, strength: f64) {
        let rise = self.config.excite * strength.clamp(0.0, 1.0);
        let v = self.drive(d);
        *v = (*v + rise).min(1.0);
    }

    /// An inhibitory message, `strength` times the configured fall.
    pub fn inhibit(&mut self, d: Drive, strength: f64) {
        let fall = self.config.inhibit * strength.clamp(0.0, 1.0);
        let v = self.drive(d);
        *v = (*v - fall).max(0.0);
    }

    /// One tick passes: each drive moves its share of the way back to the baseline.
    pub fn decay(&mut self) {
        let (b, k) = (self.config.baseline, self.config.decay);
        self.help += (b - self.help) * k;
        self.persist += (b - self.persist) * k;
    }

    /// The current action stops.
    pub fn stopped(&self) -> bool {
        self.persist < self.config.stop_below
    }

    /// Calls and requests for help are answered.
    pub fn willing(&self) -> bool {
        self.help >= self.config.help_below
    }

    /// Excited enough to change what it does: put a part it carries down and go to
    /// help.
    pub fn eager(&self) -> bool {
        self.help >= self.config.go_help_above
    }

    /// A bid's cost scaled by the drive to help: an eager agent bids lower.
    pub fn scale_bid(&self, cost: f64) -> f64 {
        cost * (1.0 + self.config.baseline - self.help)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inhibition_stops_and_decay_resumes() {
        let mut m = Motivation::new(MotivationConfig::default());
        assert!(!m.stopped() && m.willing());
        m.inhibit(Drive::Persist, 1.0);
        assert!(m.stopped(), "{m:?}");
        let mut ticks = 0;
        while m.stopped() {
            m.decay();
            ticks += 1;
        }
        assert!(ticks > 3, "an inhibition lasts a while ({ticks} ticks)");
        m.excite(Drive::Persist, 1.0);
        m.excite(Drive::Persist, 1.0);
        assert!(m.persist <= 1.0);
    }

    #[test]
    fn low_help_refuses_and_eager_bids_lower() {
        let mut m = Motivation::new(MotivationConfig::default());
        let rested = m.scale_bid(10.0);
        m.excite(Drive::Help, 1.0);
        assert!(m.scale_bid(10.0) < rested);
        assert!(m.eager(), "one excitation changes the action: {m:?}");
        for _ in 0..30 {
            m.decay();
        }
        assert!(!m.eager(), "and it wears off: {m:?}");
        m.inhibit(Drive::Help, 1.0);
        m.inhibit(Drive::Help, 1.0);
        assert!(!m.willing());
    }

    #[test]
    fn a_calming_inhibition_takes_back_one_excitation() {
        let config = MotivationConfig::default();
        let mut m = Motivation::new(config);
        m.excite(Drive::Help, 1.0);
        m.inhibit(Drive::Help, config.calming_strength());
        assert!((m.help - config.baseline).abs() < 1e-9, "{m:?}");
    }
}
