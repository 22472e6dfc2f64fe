//! `cellctl echo SERVICE`: decoded frames as JSON lines, optionally filtered on
//! fields (`--filter header.sender=1 --filter robot=2`).

use super::tap;
use anyhow::{bail, Result};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use serde_json::Value;
use std::io::Write;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct EchoArgs {
    /// The service: a topic (`sim/state`) or its full name (`cell/NAME/sim/state`).
    pub service: String,
    /// Cell name.
    #[arg(long, default_value = "default")]
    pub cell: String,
    /// Only frames whose field (dotted path) has this value, e.g. `robot=2`.
    #[arg(long = "filter", value_name = "FIELD=VALUE")]
    pub filters: Vec<String>,
    /// Stop after this many frames.
    #[arg(long)]
    pub count: Option<u64>,
    /// Stop after this long (e.g. 5s).
    #[arg(long, value_parser = crate::duration::parse_duration)]
    pub timeout: Option<Duration>,
    /// Include the payload of slice topics (maps) in full.
    #[arg(long)]
    pub payload: bool,
    /// Read the frames from a recording (MCAP) instead of a running cell.
    #[arg(long, value_name = "FILE.mcap")]
    pub file: Option<std::path::PathBuf>,
}

/// `echo --file`: the recorded frames of the topic, in log-time order.
fn run_file(args: &EchoArgs, path: &std::path::Path, filters: &[Filter]) -> Result<u8> {
    use anyhow::Context;
    let topic = tap::parse_topic(&args.cell, &args.service)?;
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    if !bytes.starts_with(mcap::MAGIC) {
        bail!("{} is not an MCAP recording", path.display());
    }
    let mut frames = Vec::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m.with_context(|| {
            format!(
                "{} is damaged (cellctl record recover salvages it)",
                path.display()
            )
        })?;
        if m.channel.topic.splitn(3, '/').nth(2) != Some(topic.path()) {
            continue;
        }
        let mut v: Value = crate::record::message_json(&m.channel, &m.data)?;
        // A slice topic's payload (a map) only when asked, as live.
        if !args.payload && v.get("user_header").is_some() {
            if let Some(o) = v.as_object_mut() {
                o.remove("payload");
            }
        }
        if filters.iter().all(|f| f.matches(&v)) {
            frames.push((m.log_time, v));
        }
    }
    frames.sort_by_key(|(t, _)| *t);
    let mut out = std::io::stdout().lock();
    for (_, v) in frames
        .iter()
        .take(args.count.map_or(usize::MAX, |c| c as usize))
    {
        writeln!(out, "{v}")?;
    }
    Ok(0)
}

/// A field filter: a dotted path and the value it must have: a string field
/// compares as it is (`name=x`), any other as its JSON text (`robot=2`, `ok=true`).
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    pub path: Vec<String>,
    pub value: String,
}

impl Filter {
    pub fn parse(text: &str) -> Result<Self> {
        let Some((path, value)) = text.split_once('=') else {
            bail!("filter {text:?}: write FIELD=VALUE, e.g. robot=2 or header.sender=1");
        };
        if path.is_empty() {
            bail!("filter {text:?}: the field is empty");
        }
        Ok(Self {
            path: path.split('.').map(str::to_string).collect(),
            value: value.to_string(),
        })
    }

    pub fn matches(&self, v: &Value) -> bool {
        let mut at = v;
        for key in &self.path {
            // A slice topic's header fields are under `user_header`.
            let next = at
                .get(key)
                .or_else(|| at.get("user_header").and_then(|h| h.get(key)));
            match next {
                Some(n) => at = n,
                None => return false,
            }
        }
        match at {
            Value::String(s) => *s == self.value,
            other => serde_json::to_string(other).is_ok_and(|text| text == self.value),
        }
    }
}

pub fn run(args: EchoArgs) -> Result<u8> {
    let topic = tap::parse_topic(&args.cell, &args.service)?;
    let filters: Vec<Filter> = args
        .filters
        .iter()
        .map(|f| Filter::parse(f))
        .collect::<Result<_>>()?;
    if let Some(path) = &args.file {
        return run_file(&args, path, &filters);
    }
    let (node, services) = super::attach(&args.cell, "echo")?;
    let tap = tap::open(&node, &services, topic, args.payload)?;
    let waitset = cell_shared::ipc::waitset()?;
    let started = Instant::now();
    let mut printed = 0u64;
    let mut closed = false;
    let mut failure = None;
    {
        let guard = waitset
            .attach_notification(tap.listener())
            .map_err(|e| anyhow::anyhow!("cannot wait on {}: {e:?}", args.service))?;
        let tick = waitset
            .attach_interval(Duration::from_millis(100))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let mut out = std::io::stdout().lock();
        let result = cell_shared::ipc::run_waitset(&waitset, |id| {
            if id.has_event_from(&guard) || id.has_event_from(&tick) {
                let r = tap.drain(&mut |frame| {
                    if args.count.is_some_and(|c| printed >= c)
                        || !filters.iter().all(|f| f.matches(&frame.json))
                    {
                        return;
                    }
                    if writeln!(out, "{}", frame.json).is_ok() {
                        printed += 1;
                    } else {
                        closed = true; // the reader went away (a closed pipe): stop
                    }
                });
                if let Err(e) = r {
                    failure = Some(e);
                    return CallbackProgression::Stop;
                }
            }
            let done = closed
                || args.count.is_some_and(|c| printed >= c)
                || args.timeout.is_some_and(|t| started.elapsed() >= t);
            if done {
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        let _ = out.flush();
        drop(tick);
        drop(guard);
        if let Err(e) = result {
            bail!("waiting on {} failed: {e:?}", args.service);
        }
        if let Ok(WaitSetRunResult::Interrupt) | Ok(WaitSetRunResult::TerminationRequest) = result {
            return Ok(0);
        }
    }
    if let Some(e) = failure {
        return Err(e);
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn filters_on_dotted_fields_and_user_headers() {
        let v = json!({"robot": 2, "header": {"sender": 1}, "ok": true});
        assert!(Filter::parse("robot=2").expect("f").matches(&v));
        assert!(!Filter::parse("robot=3").expect("f").matches(&v));
        assert!(Filter::parse("header.sender=1").expect("f").matches(&v));
        assert!(Filter::parse("ok=true").expect("f").matches(&v));
        assert!(!Filter::parse("missing=1").expect("f").matches(&v));
        let slice = json!({"user_header": {"episode": 4}, "len": 9});
        assert!(Filter::parse("episode=4").expect("f").matches(&slice));
        assert!(Filter::parse("robot").is_err());
    }
}
