//! Fault fixture: a process that sends the sim `actuator/cmd` frames no agent may
//! send — an unknown sender, a robot commanding another, an unknown command code,
//! moves of two cells or on two axes, a rotation of five quarter turns, another
//! contract version, a stale tick — `COUNT` of each, then leaves. The sim must
//! ignore or reject every one (counting them) and the cell go on.

use cell_shared::config::CellConfig;
use cell_shared::frames::{ActuatorCmd, CommandKind, Header};
use cell_shared::ipc::{self, Outlet};
use cell_shared::services::CellServices;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let (Some(cell_file), Some(count)) = (args.next(), args.next()) else {
        eprintln!("usage: cmd-garbage CELL_FILE COUNT");
        return ExitCode::from(2);
    };
    let run = || -> anyhow::Result<()> {
        let cell = CellConfig::load(std::path::Path::new(&cell_file))?;
        let count: u64 = count.parse()?;
        let config = ipc::iox_config()?;
        let node = ipc::create_node(&config, &cell.name, "cmd-garbage")?;
        let services = CellServices::new(&cell);
        let out = Outlet::open(&node, &services)?;
        let robot = cell.robots().map(|r| r.id).next().unwrap_or(1);
        let other = cell.robots().map(|r| r.id).nth(1).unwrap_or(robot);
        for seq in 0..count {
            let h = |sender: u32| Header::new(sender, seq, 0, 0);
            let mut frames = vec![
                ActuatorCmd::new(h(4242), 4242, CommandKind::Move),
                ActuatorCmd::new(h(robot), other, CommandKind::Grasp),
                ActuatorCmd::moving(h(robot), robot, [2, 0, 0]),
                ActuatorCmd::moving(h(robot), robot, [1, 1, 0]),
                ActuatorCmd::new(h(robot), robot, CommandKind::Rotate).with_arg(5),
                ActuatorCmd::new(
                    Header::new(robot, seq, u64::MAX, 0),
                    robot,
                    CommandKind::Noop,
                ),
            ];
            let mut unknown = ActuatorCmd::new(h(robot), robot, CommandKind::Noop);
            unknown.kind = 200;
            frames.push(unknown);
            let mut old = ActuatorCmd::new(h(robot), robot, CommandKind::Noop);
            old.header.contract_version = 0;
            frames.push(old);
            for f in frames {
                out.send(f)?;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cmd-garbage: {e:#}");
            ExitCode::from(1)
        }
    }
}
