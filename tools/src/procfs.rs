//! Small readings of /proc: whether a pid is alive and what it runs, CPU time.

/// Whether process `pid` exists (and is not a zombie).
pub fn alive(pid: i32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => {
            stat.rsplit(')')
                .next()
                .and_then(|rest| rest.split_whitespace().next())
                != Some("Z")
        }
        Err(_) => false,
    }
}

/// The command line of `pid`, arguments joined by spaces.
pub fn cmdline(pid: i32) -> Option<String> {
    let raw = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    Some(
        raw.split(|&b| b == 0)
            .filter(|s| !s.is_empty())
            .map(|s| String::from_utf8_lossy(s).into_owned())
            .collect::<Vec<_>>()
            .join(" "),
    )
}

/// CPU time of `pid` (all its threads) in seconds, to the nanosecond from the
/// scheduler's accounting (`/proc/PID/task/*/schedstat`), else to the clock tick
/// (`/proc/PID/stat`, 10 ms: too coarse for an idle process).
pub fn cpu_seconds(pid: i32) -> Option<f64> {
    schedstat_seconds(pid).or_else(|| stat_seconds(pid))
}

/// How long ago `pid` started (`starttime` of /proc/PID/stat against
/// /proc/uptime; to the clock tick).
pub fn age(pid: i32) -> Option<std::time::Duration> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command's `(…)`: state is field 3, starttime field 22.
    let started: f64 = stat
        .rsplit(')')
        .next()?
        .split_whitespace()
        .nth(19)?
        .parse()
        .ok()?;
    let uptime: f64 = std::fs::read_to_string("/proc/uptime")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    // SAFETY: sysconf reads a constant of the system; no memory is touched.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    (ticks > 0.0).then(|| std::time::Duration::from_secs_f64((uptime - started / ticks).max(0.0)))
}

/// Resident memory of `pid` in bytes (`VmRSS` of /proc/PID/status).
pub fn rss_bytes(pid: i32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Open file descriptors of `pid`.
pub fn open_fds(pid: i32) -> Option<usize> {
    Some(std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count())
}

fn schedstat_seconds(pid: i32) -> Option<f64> {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    let mut ns: u64 = 0;
    // A thread that ends meanwhile is skipped (its time leaves with it).
    for t in tasks.flatten() {
        let text = std::fs::read_to_string(t.path().join("schedstat")).unwrap_or_default();
        ns += text
            .split_whitespace()
            .next()
            .and_then(|v| v.parse::<u64>().ok())
            .unwrap_or(0);
    }
    Some(ns as f64 / 1e9)
}

fn stat_seconds(pid: i32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = stat.rsplit(')').next()?;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // After the command: state is field 3; utime and stime are fields 14 and 15.
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    let ticks = rustix::param::clock_ticks_per_second() as f64;
    Some((utime + stime) / ticks.max(1.0))
}

/// CPU time in jiffies: (idle, total).
pub type Jiffies = (u64, u64);

/// Jiffies of all CPUs together from the first line of `/proc/stat`: (idle,
/// total); idle counts `idle` and `iowait`.
pub fn cpu_jiffies() -> Option<Jiffies> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    parse_cpu_line(stat.lines().next()?)
}

fn parse_cpu_line(line: &str) -> Option<Jiffies> {
    let mut fields = line.split_whitespace();
    (fields.next()? == "cpu").then_some(())?;
    let v: Vec<u64> = fields.map(|f| f.parse().ok()).collect::<Option<_>>()?;
    // user nice system idle iowait irq softirq steal [guest guest_nice]: guest
    // time is counted in user already.
    let total: u64 = v.iter().take(8).sum();
    let idle = v.get(3)? + v.get(4).copied().unwrap_or(0);
    Some((idle, total))
}

/// The share of CPU time (in %) all CPUs were idle between two readings of
/// [`cpu_jiffies`].
pub fn idle_percent(before: Jiffies, after: Jiffies) -> Option<f64> {
    let total = after.1.checked_sub(before.1).filter(|&t| t > 0)?;
    let idle = after.0.checked_sub(before.0)?;
    Some(idle as f64 * 100.0 / total as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_our_own_process() {
        let me = std::process::id() as i32;
        assert!(alive(me));
        assert!(cmdline(me).is_some());
        assert!(cpu_seconds(me).is_some());
        assert!(rss_bytes(me).is_some_and(|b| b > 0));
        assert!(open_fds(me).is_some_and(|n| n >= 3));
        assert!(!alive(i32::MAX - 1));
    }

    #[test]
    fn the_cpu_line_gives_idle_with_iowait_and_the_total_without_guest_time() {
        let l = "cpu  100 5 50 800 20 3 2 10 7 0";
        assert_eq!(parse_cpu_line(l), Some((820, 990)));
        assert_eq!(parse_cpu_line("cpu0 1 2 3 4"), None);
        assert_eq!(idle_percent((820, 990), (870, 1090)), Some(50.0));
        assert_eq!(idle_percent((820, 990), (820, 990)), None);
    }
}
