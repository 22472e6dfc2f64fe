//! `[supervision]` of the cell file: how `cellctl up` keeps the cell alive — when
//! an agent that ended is started again, how often, after how long, and how long
//! an agent may go without acting before it counts as hung.

use serde::{Deserialize, Serialize};

/// When an agent that ended is started again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Never: the cell goes on without it.
    Never,
    /// When it failed (exited with an error, was killed, or hung).
    OnFailure,
    /// Whenever it ended, also cleanly.
    Always,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisionConfig {
    /// The policy of every agent that does not name its own (`restart` in `[[agents]]`).
    pub restart: RestartPolicy,
    /// Most restarts of one agent within `restart_window_ms`; one more and it stays down.
    pub max_restarts: u32,
    pub restart_window_ms: u64,
    /// Wait before the first restart; doubled for every further restart in the
    /// window, up to `max_backoff_ms`.
    pub backoff_ms: u64,
    pub max_backoff_ms: u64,
    /// An agent whose process lives but that sent no command for this long while
    /// the sim waits for it (an episode runs) is hung: killed, and its policy applies.
    pub health_timeout_ms: u64,
}

impl Default for SupervisionConfig {
    fn default() -> Self {
        Self {
            restart: RestartPolicy::OnFailure,
            max_restarts: 5,
            restart_window_ms: 60_000,
            backoff_ms: 250,
            max_backoff_ms: 5_000,
            health_timeout_ms: 10_000,
        }
    }
}

impl SupervisionConfig {
    /// The wait before restart number `n` (0-based) within the window.
    pub fn backoff(&self, n: u32) -> std::time::Duration {
        let ms = self
            .backoff_ms
            .saturating_mul(1u64 << n.min(20))
            .min(self.max_backoff_ms);
        std::time::Duration::from_millis(ms)
    }

    /// Whether an agent that ended (`failed`: not with exit code 0) is started again.
    pub fn restarts(policy: RestartPolicy, failed: bool) -> bool {
        match policy {
            RestartPolicy::Never => false,
            RestartPolicy::OnFailure => failed,
            RestartPolicy::Always => true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_up_to_its_cap_and_policies_decide() {
        let s = SupervisionConfig::default();
        assert_eq!(s.backoff(0).as_millis(), 250);
        assert_eq!(s.backoff(2).as_millis(), 1000);
        assert_eq!(s.backoff(30).as_millis(), 5000);
        assert!(SupervisionConfig::restarts(RestartPolicy::OnFailure, true));
        assert!(!SupervisionConfig::restarts(
            RestartPolicy::OnFailure,
            false
        ));
        assert!(SupervisionConfig::restarts(RestartPolicy::Always, false));
        assert!(!SupervisionConfig::restarts(RestartPolicy::Never, true));
    }
}
