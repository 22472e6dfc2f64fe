//! `cellctl record recover FILE`: a recording torn by a SIGKILL (no summary, no
//! footer, a chunk cut short) keeps every complete chunk: its messages, with their
//! channels and schemas, are written into a new, whole MCAP file.

use anyhow::{bail, Context, Result};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct RecoverArgs {
    /// The torn recording.
    pub file: PathBuf,
    /// Where to write what was saved (default: FILE with `.recovered.mcap`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// What was saved.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recovered {
    pub messages: u64,
    pub channels: usize,
    /// Why reading stopped before the end, if it did.
    pub stopped: Option<String>,
}

/// Copies every message that can be read from `torn` into a new file `out`.
pub fn recover(torn: &Path, out: &Path) -> Result<Recovered> {
    let bytes = std::fs::read(torn).with_context(|| format!("cannot read {}", torn.display()))?;
    if !bytes.starts_with(mcap::MAGIC) {
        bail!(
            "{} is not an MCAP recording (no MCAP magic at its start)",
            torn.display()
        );
    }
    let stream = match mcap::MessageStream::new(&bytes) {
        Ok(s) => s,
        Err(e) => bail!("{} is not an MCAP recording: {e}", torn.display()),
    };
    let file =
        std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut writer = mcap::Writer::new(BufWriter::new(file))?;
    let mut channel_ids: BTreeMap<u16, u16> = BTreeMap::new();
    let mut messages = 0u64;
    let mut stopped = None;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                stopped = Some(e.to_string());
                break;
            }
        };
        let id = match channel_ids.get(&m.channel.id) {
            Some(&id) => id,
            None => {
                let schema_id = match &m.channel.schema {
                    Some(s) => writer.add_schema(&s.name, &s.encoding, &s.data)?,
                    None => 0,
                };
                let id = writer.add_channel(
                    schema_id,
                    &m.channel.topic,
                    &m.channel.message_encoding,
                    &m.channel.metadata,
                )?;
                channel_ids.insert(m.channel.id, id);
                id
            }
        };
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        writer.write_to_known_channel(&header, &m.data)?;
        messages += 1;
    }
    writer.finish()?;
    Ok(Recovered {
        messages,
        channels: channel_ids.len(),
        stopped,
    })
}

pub fn run(args: RecoverArgs) -> Result<u8> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.file.with_extension("recovered.mcap"));
    let r = recover(&args.file, &out)?;
    eprintln!(
        "recovered {} messages on {} channels into {}{}",
        r.messages,
        r.channels,
        out.display(),
        r.stopped
            .as_ref()
            .map_or(String::new(), |why| format!(" (the rest is torn: {why})"))
    );
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recording(path: &Path, n: u32) {
        let f = std::fs::File::create(path).expect("file");
        let opts = mcap::WriteOptions::new().chunk_size(Some(4096));
        let mut w = opts.create(BufWriter::new(f)).expect("writer");
        let s = w.add_schema("t", "jsonschema", b"{}").expect("schema");
        let c = w
            .add_channel(s, "cell/x/sim/state", "json", &BTreeMap::new())
            .expect("channel");
        for i in 0..n {
            let h = mcap::records::MessageHeader {
                channel_id: c,
                sequence: i,
                log_time: i as u64,
                publish_time: i as u64,
            };
            w.write_to_known_channel(&h, format!("{{\"i\":{i}}}").as_bytes())
                .expect("message");
        }
        w.finish().expect("finish");
    }

    #[test]
    fn a_torn_file_keeps_its_complete_chunks() {
        let dir = std::env::temp_dir().join(format!("recover-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let whole = dir.join("whole.mcap");
        recording(&whole, 2000);
        let bytes = std::fs::read(&whole).expect("read");
        let torn = dir.join("torn.mcap");
        std::fs::write(&torn, &bytes[..bytes.len() / 2]).expect("torn");
        let out = dir.join("saved.mcap");
        let r = recover(&torn, &out).expect("recovers");
        assert!(r.messages > 100 && r.messages < 2000, "{r:?}");
        assert!(r.stopped.is_some());
        let saved = std::fs::read(&out).expect("saved");
        let again: Vec<_> = mcap::MessageStream::new(&saved)
            .expect("a whole file")
            .collect::<Result<_, _>>()
            .expect("every message");
        assert_eq!(again.len() as u64, r.messages);
        assert!(
            again.windows(2).all(|w| w[1].sequence == w[0].sequence + 1),
            "in order, from the start"
        );
        std::fs::write(dir.join("junk.mcap"), b"not a recording").expect("junk");
        assert!(recover(&dir.join("junk.mcap"), &dir.join("j.out"))
            .expect_err("junk")
            .to_string()
            .contains("not an MCAP"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn no_corruption_of_a_recording_makes_a_reader_panic() {
        let dir = std::env::temp_dir().join(format!("recover-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let whole = dir.join("whole.mcap");
        recording(&whole, 200);
        let bytes = std::fs::read(&whole).expect("read");
        let mut rng = cell_shared::rng::SplitMix64::new(2);
        for i in 0..60 {
            let torn = dir.join(format!("t{i}.mcap"));
            std::fs::write(&torn, rng.mutate(&bytes)).expect("write");
            let _ = recover(&torn, &dir.join(format!("o{i}.mcap")));
            if let Ok(stream) = mcap::MessageStream::new(&std::fs::read(&torn).expect("read")) {
                for m in stream.flatten() {
                    let _ = crate::record::message_json(&m.channel, &m.data);
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
