//! What a process of a run is told about the network ([`ZenohOptions`]), and the Zenoh
//! configuration made from it ([`ZenohOptions::config`]).
//!
//! Precedence, lowest first: this crate's defaults (below), the JSON5 file of `--zenoh-config`,
//! then the flags (`--listen`, `--connect`, the TLS files). The defaults:
//!
//! - mode: `router` for the coordinator (agents need only its address), `client` for agents
//!   (waiting up to 10 s for the router);
//! - no endpoint of its own: an agent listens nowhere and the coordinator only where told
//!   (Zenoh's own default would listen on every interface);
//! - scouting off, multicast and gossip alike: a process meets only the endpoints it is given;
//! - lease [`DEFAULT_LEASE`] with four keep-alives per lease, so that a peer whose host stops
//!   answering is dropped within the lease (Zenoh's default is 10 s);
//! - a failed connection retried every 100 ms at first (an agent may start before its router);
//! - with TLS files: mutual authentication (`enable_mtls`), both sides checked against the CA.
//!
//! Every endpoint must be `tls/…`; `tcp/…` is refused unless [`ZenohOptions::plain_tcp`] is set
//! (the frames are still authenticated by the run's MAC, but anyone who reaches the port can
//! read them and join the Zenoh network).

use std::path::{Path, PathBuf};
use std::time::Duration;

use formation_link::ids::Role;

/// The lease a process announces: a peer that sends nothing for this long is dropped.
/// 1 s keeps the detection of a host cut off within the runtime's 2 s (measured in
/// tests/netns.rs); keep-alives go every quarter of it.
pub const DEFAULT_LEASE: Duration = Duration::from_secs(1);

/// The certificate authority, certificate and key of a process (PEM files).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsFiles {
    /// The CA every peer's certificate must be signed by.
    pub ca: PathBuf,
    /// This process's certificate (used both to listen and to connect).
    pub cert: PathBuf,
    /// Its private key.
    pub key: PathBuf,
}

/// How a process reaches the others over Zenoh (what a launcher hands each child as its
/// transport's options).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZenohOptions {
    /// A Zenoh JSON5 configuration file (applied over the defaults, under the flags).
    pub config_file: Option<PathBuf>,
    /// Endpoints to listen on (`tls/ADDR:PORT`; the coordinator's is what agents connect to).
    pub listen: Vec<String>,
    /// Endpoints to connect to (an agent: the coordinator's).
    pub connect: Vec<String>,
    /// Mutual TLS.
    pub tls: Option<TlsFiles>,
    /// Accept `tcp/` endpoints (unencrypted, anyone may connect).
    pub plain_tcp: bool,
}

/// Why the options make no usable configuration.
#[derive(Debug, thiserror::Error)]
pub enum OptionsError {
    /// The configuration file cannot be read or parsed.
    #[error("cannot read the Zenoh configuration {path}: {reason}")]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Zenoh refused a value.
    #[error("Zenoh refuses {key} = {value}: {reason}")]
    Value {
        /// The configuration key.
        key: String,
        /// The value.
        value: String,
        /// Why.
        reason: String,
    },
    /// A plain TCP endpoint without `--plain-tcp`.
    #[error(
        "{endpoint}: plain TCP is unencrypted and open to anyone who reaches the port; use tls/ \
         with --tls-ca, --tls-cert and --tls-key, or pass --plain-tcp to accept it"
    )]
    PlainTcp {
        /// The endpoint.
        endpoint: String,
    },
    /// A TLS endpoint without certificates.
    #[error("{endpoint}: a tls/ endpoint needs --tls-ca, --tls-cert and --tls-key (PEM files)")]
    NoCertificates {
        /// The endpoint.
        endpoint: String,
    },
    /// A protocol this build does not carry.
    #[error("{endpoint}: only tls/ADDR:PORT (and, with --plain-tcp, tcp/ADDR:PORT) endpoints are supported")]
    Protocol {
        /// The endpoint.
        endpoint: String,
    },
    /// A TLS file that cannot be read.
    #[error("{what} {path}: {reason}")]
    TlsFile {
        /// CA, certificate or key.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Nothing to listen on or connect to.
    #[error(
        "the {role} has no endpoint: give the coordinator --listen tls/ADDR:PORT and every agent \
         --connect tls/ADDR:PORT (or endpoints in --zenoh-config)"
    )]
    NoEndpoint {
        /// The role.
        role: String,
    },
}

fn insert(cfg: &mut zenoh::Config, key: &str, value: &str) -> Result<(), OptionsError> {
    cfg.insert_json5(key, value).map_err(|e| OptionsError::Value {
        key: key.into(),
        value: value.into(),
        reason: e.to_string(),
    })
}

/// Applies every leaf of `v` (objects walked, anything else set whole) under `prefix`.
fn apply(cfg: &mut zenoh::Config, prefix: &str, v: &serde_json::Value) -> Result<(), OptionsError> {
    match v {
        serde_json::Value::Object(m) if !m.is_empty() => {
            for (k, child) in m {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}/{k}") };
                apply(cfg, &key, child)?;
            }
            Ok(())
        }
        other => insert(cfg, prefix, &other.to_string()),
    }
}

fn json_list(items: &[String]) -> String {
    serde_json::Value::from(items.to_vec()).to_string()
}

impl ZenohOptions {
    /// The Zenoh configuration of a process in `role`.
    pub fn config(&self, role: Role) -> Result<zenoh::Config, OptionsError> {
        let mut cfg = zenoh::Config::default();
        // Agents are clients of the router: a peer behind a router does not see the other
        // peers' liveliness tokens, so Method II's agents took their neighbours for gone. A
        // client waits up to 10 s for a router that starts after it.
        let mode = if role == Role::Coordinator { "router" } else { "client" };
        insert(&mut cfg, "mode", &format!("\"{mode}\""))?;
        if role != Role::Coordinator {
            insert(&mut cfg, "connect/timeout_ms", "10000")?;
        }
        insert(&mut cfg, "listen/endpoints", "[]")?;
        insert(&mut cfg, "scouting/multicast/enabled", "false")?;
        insert(&mut cfg, "scouting/gossip/enabled", "false")?;
        insert(&mut cfg, "transport/link/tx/lease", &DEFAULT_LEASE.as_millis().to_string())?;
        insert(&mut cfg, "transport/link/tx/keep_alive", "4")?;
        // `connect/retry` is unset by default: its leaves cannot be set one by one.
        insert(
            &mut cfg,
            "connect/retry",
            "{ period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2 }",
        )?;
        if let Some(path) = &self.config_file {
            let err = |reason: String| OptionsError::File { path: path.clone(), reason };
            let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
            let v: serde_json::Value = json5::from_str(&text).map_err(|e| err(e.to_string()))?;
            apply(&mut cfg, "", &v)?;
        }
        if !self.listen.is_empty() {
            insert(&mut cfg, "listen/endpoints", &json_list(&self.listen))?;
        }
        if !self.connect.is_empty() {
            insert(&mut cfg, "connect/endpoints", &json_list(&self.connect))?;
        }
        if let Some(tls) = &self.tls {
            for (what, p) in [("the CA", &tls.ca), ("the certificate", &tls.cert), ("the key", &tls.key)] {
                readable(what, p)?;
            }
            let s = |p: &Path| serde_json::Value::from(p.display().to_string()).to_string();
            insert(&mut cfg, "transport/link/tls/root_ca_certificate", &s(&tls.ca))?;
            insert(&mut cfg, "transport/link/tls/listen_certificate", &s(&tls.cert))?;
            insert(&mut cfg, "transport/link/tls/listen_private_key", &s(&tls.key))?;
            insert(&mut cfg, "transport/link/tls/connect_certificate", &s(&tls.cert))?;
            insert(&mut cfg, "transport/link/tls/connect_private_key", &s(&tls.key))?;
            insert(&mut cfg, "transport/link/tls/enable_mtls", "true")?;
        }
        self.check_endpoints(&cfg, role)?;
        Ok(cfg)
    }

    /// Every endpoint is TLS with certificates, or TCP when asked for; a process has at least one.
    fn check_endpoints(&self, cfg: &zenoh::Config, role: Role) -> Result<(), OptionsError> {
        let mut all = Vec::new();
        for key in ["listen/endpoints", "connect/endpoints"] {
            let json = cfg.get_json(key).unwrap_or_default();
            all.extend(endpoints_of(&json));
        }
        if all.is_empty() {
            return Err(OptionsError::NoEndpoint { role: role.to_string() });
        }
        let has_tls = cfg
            .get_json("transport/link/tls/root_ca_certificate")
            .is_ok_and(|v| v != "null" && !v.is_empty());
        for e in all {
            let proto = e.split('/').next().unwrap_or("");
            match proto {
                "tls" if !has_tls => return Err(OptionsError::NoCertificates { endpoint: e }),
                "tls" => {}
                "tcp" if !self.plain_tcp => return Err(OptionsError::PlainTcp { endpoint: e }),
                "tcp" => {}
                _ => return Err(OptionsError::Protocol { endpoint: e }),
            }
        }
        Ok(())
    }
}

/// The endpoint strings in a configuration value: a list, or per-mode lists.
fn endpoints_of(json: &str) -> Vec<String> {
    fn walk(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::String(s) => out.push(s.clone()),
            serde_json::Value::Array(a) => a.iter().for_each(|x| walk(x, out)),
            serde_json::Value::Object(m) => m.values().for_each(|x| walk(x, out)),
            _ => {}
        }
    }
    let mut out = Vec::new();
    if let Ok(v) = serde_json::from_str::<serde_json::Value>(json) {
        walk(&v, &mut out);
    }
    out
}

fn readable(what: &'static str, path: &Path) -> Result<(), OptionsError> {
    std::fs::File::open(path).map(|_| ()).map_err(|e| OptionsError::TlsFile {
        what,
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(listen: &[&str], connect: &[&str]) -> ZenohOptions {
        ZenohOptions {
            listen: listen.iter().map(|s| s.to_string()).collect(),
            connect: connect.iter().map(|s| s.to_string()).collect(),
            ..ZenohOptions::default()
        }
    }

    #[test]
    fn plain_tcp_only_when_asked_and_tls_only_with_certificates() {
        let e = opts(&["tcp/127.0.0.1:7447"], &[]).config(Role::Coordinator).unwrap_err();
        assert!(matches!(e, OptionsError::PlainTcp { .. }), "{e}");
        assert!(e.to_string().contains("--plain-tcp"));
        let mut o = opts(&["tcp/127.0.0.1:7447"], &[]);
        o.plain_tcp = true;
        let cfg = o.config(Role::Coordinator).unwrap();
        assert_eq!(cfg.get_json("mode").unwrap(), "\"router\"");
        assert_eq!(cfg.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(cfg.get_json("scouting/gossip/enabled").unwrap(), "false");
        assert_eq!(cfg.get_json("transport/link/tx/lease").unwrap(), "1000");
        let e = opts(&[], &["tls/127.0.0.1:7447"]).config(Role::Agent(0)).unwrap_err();
        assert!(matches!(e, OptionsError::NoCertificates { .. }), "{e}");
        let e = opts(&[], &["udp/127.0.0.1:7447"]).config(Role::Agent(0)).unwrap_err();
        assert!(matches!(e, OptionsError::Protocol { .. }), "{e}");
        let e = opts(&[], &[]).config(Role::Agent(0)).unwrap_err();
        assert!(matches!(e, OptionsError::NoEndpoint { .. }), "{e}");
    }

    #[test]
    fn the_file_overrides_defaults_and_flags_override_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("z.json5");
        std::fs::write(
            &f,
            "{ // a comment\n scouting: { gossip: { enabled: true } },\n transport: { link: { tx: { lease: 700 } } },\n connect: { endpoints: [\"tcp/10.0.0.1:1\"] } }",
        )
        .unwrap();
        let mut o = opts(&[], &["tcp/127.0.0.1:9"]);
        o.plain_tcp = true;
        o.config_file = Some(f.clone());
        let cfg = o.config(Role::Agent(1)).unwrap();
        assert_eq!(cfg.get_json("scouting/gossip/enabled").unwrap(), "true", "the file turns gossip on");
        assert_eq!(cfg.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(cfg.get_json("transport/link/tx/lease").unwrap(), "700");
        assert_eq!(cfg.get_json("connect/endpoints").unwrap(), "[\"tcp/127.0.0.1:9\"]", "the flag wins");
        assert_eq!(cfg.get_json("mode").unwrap(), "\"client\"");
        std::fs::write(&f, "{ not json5").unwrap();
        assert!(matches!(o.config(Role::Agent(1)), Err(OptionsError::File { .. })));
    }

    #[test]
    fn tls_files_must_exist() {
        let mut o = opts(&["tls/127.0.0.1:7447"], &[]);
        o.tls = Some(TlsFiles { ca: "/nonexistent/ca.pem".into(), cert: "c".into(), key: "k".into() });
        let e = o.config(Role::Coordinator).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/ca.pem"), "{e}");
    }
}
