//! Fault fixture: a process that joins a cell's `collab` service and sends frames
//! no agent may act on — an unknown kind, a sender that is not an agent of the
//! cell, another contract version — `--count` of each, then leaves. The agents
//! must drop every one and count it by reason.

use cell_shared::config::CellConfig;
use cell_shared::frames::{Collab, CollabKind, Drive, Header, Message, BROADCAST};
use cell_shared::ipc::{self, Outlet};
use cell_shared::services::CellServices;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let (Some(cell_file), Some(count)) = (args.next(), args.next()) else {
        eprintln!("usage: collab-garbage CELL_FILE COUNT");
        return ExitCode::from(2);
    };
    let run = || -> anyhow::Result<()> {
        let cell = CellConfig::load(std::path::Path::new(&cell_file))?;
        let count: u64 = count.parse()?;
        let config = ipc::iox_config()?;
        let node = ipc::create_node(&config, &cell.name, "collab-garbage")?;
        let services = CellServices::new(&cell);
        let out = Outlet::open(&node, &services)?;
        let leader = cell.leader_capable()[0];
        for seq in 0..count {
            // An unknown kind, in the leader's name.
            let mut bad = Collab::new(
                Header::new(leader, seq, 0, 0),
                CollabKind::Inhibit,
                BROADCAST,
                0,
            );
            bad.kind = 200;
            out.send(bad)?;
            // A well-formed message from a sender that is no agent of the cell.
            let mut stranger = Collab::carrying(
                BROADCAST,
                0,
                Message::Inhibit {
                    drive: Drive::Persist,
                    strength: 1.0,
                },
            );
            stranger.header = Header::new(4242, seq, 0, 0);
            out.send(stranger)?;
            // Another contract version.
            let mut old = Collab::new(
                Header::new(leader, seq, 0, 0),
                CollabKind::Inhibit,
                BROADCAST,
                0,
            );
            old.header.contract_version = 0;
            out.send(old)?;
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("collab-garbage: {e:#}");
            ExitCode::from(1)
        }
    }
}
