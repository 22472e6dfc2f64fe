//! Which CPUs the calling thread may run on (rustix: no `unsafe`). The soak pins
//! itself before it starts the cell, so every child inherits the set; the
//! transport bench places its two sides.

use anyhow::{bail, Context, Result};
use rustix::thread::CpuSet;

/// The CPUs the calling thread may run on.
pub fn allowed_cpus() -> Result<Vec<usize>> {
    let set = rustix::thread::sched_getaffinity(None).context("cannot read the CPUs allowed")?;
    Ok((0..CpuSet::MAX_CPU).filter(|&c| set.is_set(c)).collect())
}

/// Keeps the calling thread (and what it starts from now on) on `cpus`.
pub fn pin(cpus: &[usize]) -> Result<()> {
    let mut set = CpuSet::new();
    for &c in cpus {
        if c >= CpuSet::MAX_CPU {
            bail!("cannot run on CPUs {cpus:?}: there is no CPU {c}");
        }
        set.set(c);
    }
    rustix::thread::sched_setaffinity(None, &set)
        .with_context(|| format!("cannot run on CPUs {cpus:?}"))
}
