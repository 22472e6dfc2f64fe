//! Signals to processes by pid, without `unsafe` (rustix): the supervisor, the
//! soak and the benches signal only processes they started.

pub use rustix::process::Signal;

/// Sends `sig` to process `pid`; a pid that names no process (0 or negative:
/// a group, or every process) is refused rather than sent to.
pub fn send(pid: i32, sig: Signal) -> std::io::Result<()> {
    // (Pid::from_raw asserts a pid is not negative: checked first.)
    let one = match pid > 0 {
        true => rustix::process::Pid::from_raw(pid),
        false => None,
    };
    let Some(pid) = one else {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{pid} is not one process"),
        ));
    };
    rustix::process::kill_process(pid, sig).map_err(std::io::Error::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_group_or_every_process_is_never_signalled() {
        for pid in [0, -1, -5] {
            assert!(send(pid, Signal::TERM).is_err(), "{pid}");
        }
    }
}
