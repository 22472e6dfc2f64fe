//! A cell over several hosts: each host an iceoryx2 domain of its own (its own
//! resource prefix), its services made with the cell's QoS before anything
//! joins it, and one link per domain (`cell-link`: upstream's iceoryx2 link over
//! its Zenoh carrier) joining every pair of hosts. On one machine the links meet
//! on Unix sockets in the run folder, which only this user can reach (it is
//! private); hosts with addresses meet over QUIC with mutual TLS (`[link.tls]`).
//! Only the services the remote agents need cross.

use crate::up::group::Spec;
use anyhow::{bail, Context, Result};
use cell_shared::config::{CellConfig, TlsConfig};
use cell_shared::ipc::{self, Ipc};
use cell_shared::paths::CellPaths;
use cell_shared::services::CellServices;
use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::prelude::{FileName, SemanticString};
use std::path::{Path, PathBuf};

/// The link between hosts (`tools/link`, built by `scripts/build-link`).
pub const LINK_BINARY: &str = "cell-link";
/// Where `cellctl` looks for the link first.
pub const LINK_BIN_ENV: &str = "CELL_LINK_BIN";

/// In the run folder: each host's name and iceoryx2 prefix, a line each, the
/// first host's first (for the inspection tools).
pub const DOMAINS_FILE: &str = "hosts/domains";

/// The domains of cell `cell` as its running `cellctl up` wrote them: each
/// host's name and iceoryx2 config, the first host's first. A cell of one host
/// (or one not up) is its first host alone, named "".
pub fn domains_of(cell: &str) -> Result<Vec<(String, Config)>> {
    let base = ipc::iox_config()?;
    let file = CellPaths::from_env(cell).run_dir().join(DOMAINS_FILE);
    let Ok(text) = std::fs::read_to_string(&file) else {
        return Ok(vec![(String::new(), base)]);
    };
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let (Some(name), Some(prefix), None) = (words.next(), words.next(), words.next()) else {
            bail!(
                "{} line {}: {line:?} is not `host prefix`",
                file.display(),
                i + 1
            );
        };
        // Each line's own prefix: the first host's is the base's, and a
        // machine that runs one host's part lists that host alone.
        let mut config = base.clone();
        config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| {
            anyhow::anyhow!(
                "{} line {}: {prefix:?} is not a prefix: {e:?}",
                file.display(),
                i + 1
            )
        })?;
        out.push((name.to_string(), config));
    }
    if out.is_empty() {
        out.push((String::new(), base));
    }
    Ok(out)
}

/// The longest path a Unix socket's address holds (`sun_path`, less its NUL).
const MAX_SOCKET_PATH: usize = 107;

/// One host's domain, held for the run.
struct Domain {
    /// Its index in `[[hosts]]`.
    index: usize,
    name: String,
    config: Config,
    /// The `CELL_IOX2_PREFIX` its children get.
    prefix: String,
    /// The link's Zenoh config.
    zenoh: PathBuf,
    /// The services, made before a link could mirror one with iceoryx2's
    /// defaults (kept while these live).
    _services: Vec<Box<dyn std::any::Any>>,
    _node: Node<Ipc>,
}

/// The hosts of a cell of more than one.
pub struct Hosts {
    domains: Vec<Domain>,
    link: PathBuf,
}

impl std::fmt::Debug for Hosts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = self.domains.iter().map(|d| d.name.as_str()).collect();
        f.debug_struct("Hosts")
            .field("hosts", &names)
            .field("link", &self.link)
            .finish_non_exhaustive()
    }
}

impl Hosts {
    /// Makes every host's domain (or host `only`'s: one machine's part) and its
    /// link's files in `run_dir/hosts`; `None` for a cell of one host.
    pub fn prepare(
        cell: &CellConfig,
        base: &Config,
        run_dir: &Path,
        only: Option<usize>,
    ) -> Result<Option<Self>> {
        let domains_file = run_dir.join(DOMAINS_FILE);
        if !cell.multi_host() {
            let _ = std::fs::remove_file(&domains_file);
            return Ok(None);
        }
        let link = link_binary()?;
        let services = CellServices::new(cell);
        let root = run_dir.join("hosts");
        cell_shared::paths::create_private_dir(&root)
            .with_context(|| format!("cannot create {}", root.display()))?;
        let tls = cell
            .link
            .tls
            .as_ref()
            .map(LinkCertificates::find)
            .transpose()?;
        let socket = |i: usize| root.join(format!("{}.sock", cell.hosts[i].name));
        let endpoint = |i: usize| -> Result<String> {
            if let Some(address) = &cell.hosts[i].address {
                return Ok(format!("quic/{address}"));
            }
            let path = socket(i);
            if path.as_os_str().len() > MAX_SOCKET_PATH {
                bail!(
                    "the link's socket {} is longer than a Unix socket's {MAX_SOCKET_PATH} bytes: use a shorter --state-dir",
                    path.display()
                );
            }
            Ok(format!("unixsock-stream/{}", path.display()))
        };
        let connect_timeout_ms = cell.link.connect_timeout_ms;
        let mut domains = Vec::new();
        for (i, host) in cell.hosts.iter().enumerate() {
            if only.is_some_and(|o| o != i) {
                continue;
            }
            let config = ipc::host_config(base, cell, i)?;
            // Each host connects to every host before it: every pair is
            // joined, so what an agent sends reaches the agents of every other
            // host straight (a link carries no sample it did not take from its
            // own domain).
            let connect = (0..i).map(endpoint).collect::<Result<Vec<_>>>()?;
            let zenoh = root.join(format!("{}.json5", host.name));
            let text = zenoh_config(&endpoint(i)?, &connect, connect_timeout_ms, tls.as_ref());
            std::fs::write(&zenoh, text)
                .with_context(|| format!("cannot write {}", zenoh.display()))?;
            let node = ipc::create_node(&config, &cell.name, &format!("host-{}", host.name))?;
            let held = services.create_all(&node).with_context(|| {
                format!("cannot make the cell's services on host {:?}", host.name)
            })?;
            domains.push(Domain {
                index: i,
                name: host.name.clone(),
                prefix: config.global.prefix.to_string(),
                config,
                zenoh,
                _services: held,
                _node: node,
            });
        }
        let listing: String = domains
            .iter()
            .map(|d| format!("{} {}\n", d.name, d.prefix))
            .collect();
        std::fs::write(&domains_file, listing)
            .with_context(|| format!("cannot write {}", domains_file.display()))?;
        Ok(Some(Self { domains, link }))
    }

    /// Every host's iceoryx2 config, the first host's first.
    pub fn configs(&self) -> Vec<Config> {
        self.domains.iter().map(|d| d.config.clone()).collect()
    }

    /// What an agent on host `index` gets added to its environment.
    pub fn agent_env(&self, index: usize) -> Vec<(String, String)> {
        match self.domains.iter().find(|d| d.index == index) {
            Some(d) if index > 0 => vec![(ipc::PREFIX_ENV.to_string(), d.prefix.clone())],
            _ => Vec::new(),
        }
    }

    /// How to start each host's link: woken by the peers' data and by the
    /// events of what it carries, bridging only that.
    pub fn link_specs(&self, cell: &CellConfig, paths: &CellPaths) -> Vec<Spec> {
        let services = CellServices::new(cell);
        self.domains
            .iter()
            .map(|d| {
                let (i, name) = (d.index, format!("link-{}", d.name));
                let mut args = vec![
                    "--prefix".to_string(),
                    d.prefix.clone(),
                    "--node".to_string(),
                    ipc::node_name(&cell.name, &name),
                    "--zenoh-config".to_string(),
                    d.zenoh.display().to_string(),
                ];
                for topic in cell.crossing_topics(i) {
                    let service = services.name(topic);
                    args.extend(["--allow".to_string(), service.clone()]);
                    args.extend(["--wake-on".to_string(), service]);
                }
                Spec::plain(name.clone(), self.link.clone(), args, paths.log_file(&name))
            })
            .collect()
    }
}

/// The PEM files of `[link.tls]`, as absolute paths that could be read.
#[derive(Debug, Clone)]
pub struct LinkCertificates {
    ca: PathBuf,
    cert: PathBuf,
    key: PathBuf,
}

impl LinkCertificates {
    /// Checks that each file can be read (saying which key names one that
    /// cannot) and makes its path absolute: the link runs in another folder.
    pub fn find(tls: &TlsConfig) -> Result<Self> {
        let absolute = |key: &str, p: &Path| -> Result<PathBuf> {
            let p = std::path::absolute(p)
                .with_context(|| format!("link.tls.{key}: {} is not a path", p.display()))?;
            std::fs::File::open(&p)
                .with_context(|| format!("link.tls.{key}: cannot read {}", p.display()))?;
            Ok(p)
        };
        Ok(Self {
            ca: absolute("ca", &tls.ca)?,
            cert: absolute("cert", &tls.cert)?,
            key: absolute("key", &tls.key)?,
        })
    }
}

/// A JSON5 string of `s`.
fn quoted(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

/// The Zenoh config of a link: a peer listening on `listen` (and on nothing
/// else: no other port, no scouting), connecting to `connect`; one it cannot
/// reach within `connect_timeout_ms` makes it exit. With `tls`, both sides of
/// every TLS link show their certificate and check the other's.
pub fn zenoh_config(
    listen: &str,
    connect: &[String],
    connect_timeout_ms: u64,
    tls: Option<&LinkCertificates>,
) -> String {
    let connect: Vec<String> = connect.iter().map(|e| quoted(e)).collect();
    let transport = match tls {
        None => String::new(),
        Some(c) => {
            let (ca, cert, key) = (
                quoted(&c.ca.display().to_string()),
                quoted(&c.cert.display().to_string()),
                quoted(&c.key.display().to_string()),
            );
            format!(
                "  transport: {{\n    link: {{\n      tls: {{\n        root_ca_certificate: {ca},\n        listen_certificate: {cert},\n        listen_private_key: {key},\n        connect_certificate: {cert},\n        connect_private_key: {key},\n        enable_mtls: true,\n        verify_name_on_connect: true,\n      }},\n    }},\n  }},\n"
            )
        }
    };
    format!(
        "{{\n  mode: \"peer\",\n  listen: {{ endpoints: [{}] }},\n  connect: {{\n    endpoints: [{}],\n    timeout_ms: {connect_timeout_ms},\n    exit_on_failure: true,\n  }},\n  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},\n{transport}}}\n",
        quoted(listen),
        connect.join(", ")
    )
}

/// The link binary: `$CELL_LINK_BIN`, else `target/link/release` beside the
/// cell's binaries (where `scripts/build-link` puts it), else beside them, else
/// on `PATH`.
pub fn link_binary() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os(LINK_BIN_ENV).filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        if !p.is_file() {
            bail!("{LINK_BIN_ENV}={} is not a file", p.display());
        }
        return Ok(p);
    }
    let dir = crate::children::bin_dir()?;
    let mut places = vec![dir.join("../link/release"), dir.clone()];
    places.extend(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    ));
    places
        .into_iter()
        .map(|d| d.join(LINK_BINARY))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            anyhow::anyhow!(
                "a cell of several hosts needs its link between hosts, {LINK_BINARY}, and it is not built: run scripts/build-link (it builds tools/link into target/link), or set {LINK_BIN_ENV}"
            )
        })
}

/// The topics the links carry, by host (for people: `cellctl up` says it).
pub fn describe(cell: &CellConfig) -> String {
    (1..cell.hosts.len())
        .map(|i| {
            let topics: Vec<&str> = cell.crossing_topics(i).iter().map(|t| t.path()).collect();
            format!(
                "host {:?} (agents {:?}): {}",
                cell.hosts[i].name,
                cell.agents_on_host(i),
                topics.join(", ")
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_links_zenoh_config_listens_on_its_socket_only_and_connects_to_the_hosts_before_it() {
        let first = zenoh_config("unixsock-stream//r/hosts/main.sock", &[], 5_000, None);
        assert!(first.contains("listen: { endpoints: [\"unixsock-stream//r/hosts/main.sock\"] }"));
        assert!(first.contains("endpoints: [],"));
        assert!(first.contains("multicast: { enabled: false }"));
        assert!(!first.contains("tcp/") && !first.contains("tls"));
        let third = zenoh_config(
            "unixsock-stream//r/hosts/c.sock",
            &[
                "unixsock-stream//r/hosts/main.sock".into(),
                "unixsock-stream//r/hosts/b.sock".into(),
            ],
            5_000,
            None,
        );
        assert!(third.contains(
            "endpoints: [\"unixsock-stream//r/hosts/main.sock\", \"unixsock-stream//r/hosts/b.sock\"],"
        ));
        assert!(third.contains("timeout_ms: 5000,") && third.contains("exit_on_failure: true,"));
    }

    #[test]
    fn links_over_tcp_show_and_check_certificates() {
        let c = LinkCertificates {
            ca: "/c/ca.pem".into(),
            cert: "/c/host.pem".into(),
            key: "/c/host \"key\".pem".into(),
        };
        let text = zenoh_config(
            "tls/10.0.0.2:7448",
            &["tls/10.0.0.1:7447".into()],
            5_000,
            Some(&c),
        );
        for want in [
            "endpoints: [\"tls/10.0.0.2:7448\"]",
            "endpoints: [\"tls/10.0.0.1:7447\"],",
            "root_ca_certificate: \"/c/ca.pem\"",
            "enable_mtls: true",
            "verify_name_on_connect: true",
            "connect_private_key: \"/c/host \\\"key\\\".pem\"",
        ] {
            assert!(text.contains(want), "{want} in\n{text}");
        }
    }
}
