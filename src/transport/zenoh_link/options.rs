//! Where a node's Zenoh session listens and connects, and the Zenoh configuration built from it:
//! peer mode, the given endpoints only, no multicast or gossip scouting, and listening on the
//! loopback interface unless the network is opened explicitly.

use crate::transport::link::TransportError;
use std::net::IpAddr;
use std::path::PathBuf;

/// The hardware node's default listening endpoint: this machine only, Zenoh's usual port.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";
/// The controller node's default endpoint to connect to: the hardware node on this machine.
pub const DEFAULT_CONNECT: &str = DEFAULT_LISTEN;

/// Where a node's Zenoh session listens and connects.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ZenohEndpoints {
    /// Endpoints to listen on (`tcp/ADDR:PORT`).
    pub listen: Vec<String>,
    /// Endpoints to connect to (`tcp/HOST:PORT`); a peer that is not up yet is retried.
    pub connect: Vec<String>,
    /// Allow listening on an address other than loopback (the network can then reach the
    /// node; see the README's "Two hosts over Zenoh" for what a peer can do).
    pub open_network: bool,
    /// A Zenoh configuration file (JSON5) to start from: access control, authentication and
    /// transport settings apply; mode, endpoints and scouting are always the ones above.
    pub config_file: Option<PathBuf>,
}

fn bad(what: &'static str, message: String) -> TransportError {
    TransportError {
        engine: "zenoh",
        what,
        message,
    }
}

/// The host and port of a `tcp/HOST:PORT` endpoint (brackets kept off an IPv6 host).
fn tcp_host(endpoint: &str) -> Result<(&str, u16), TransportError> {
    let rest = endpoint.strip_prefix("tcp/").ok_or_else(|| {
        bad(
            "endpoint",
            format!("`{endpoint}`: only tcp/HOST:PORT endpoints are built in"),
        )
    })?;
    // Zenoh's `?metadata` and `#config` suffixes are not part of the address.
    let address = rest.split(['?', '#']).next().unwrap_or(rest);
    let (host, port) = address.rsplit_once(':').ok_or_else(|| {
        bad(
            "endpoint",
            format!("`{endpoint}`: expected tcp/HOST:PORT, such as {DEFAULT_LISTEN}"),
        )
    })?;
    let port = port
        .parse::<u16>()
        .map_err(|e| bad("endpoint", format!("`{endpoint}`: port `{port}`: {e}")))?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() {
        return Err(bad("endpoint", format!("`{endpoint}`: the host is empty")));
    }
    Ok((host, port))
}

/// Whether `host` is this machine only.
fn is_loopback(host: &str) -> bool {
    host == "localhost" || host.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

impl ZenohEndpoints {
    /// The hardware node's defaults: listen on [`DEFAULT_LISTEN`], connect nowhere.
    pub fn hardware_default() -> Self {
        Self {
            listen: vec![DEFAULT_LISTEN.into()],
            ..Self::default()
        }
    }

    /// The controller node's defaults: connect to [`DEFAULT_CONNECT`], listen nowhere.
    pub fn controller_default() -> Self {
        Self {
            connect: vec![DEFAULT_CONNECT.into()],
            ..Self::default()
        }
    }

    /// Checks every endpoint: TCP, a port, and a loopback listening address unless the network
    /// is opened; a node with neither listens nor connects is refused (it would reach no one).
    pub fn check(&self) -> Result<(), TransportError> {
        if self.listen.is_empty() && self.connect.is_empty() {
            return Err(bad(
                "endpoints",
                "no endpoint to listen on or connect to".into(),
            ));
        }
        for e in &self.connect {
            tcp_host(e)?;
        }
        for e in &self.listen {
            let (host, _) = tcp_host(e)?;
            if !is_loopback(host) && !self.open_network {
                return Err(bad(
                    "listen endpoint",
                    format!(
                        "`{e}` is reachable from the network: a peer there can command the \
                         robot; pass --zenoh-open-network to listen on it anyway"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The Zenoh configuration of these endpoints.
    pub fn config(&self) -> Result<zenoh::Config, TransportError> {
        self.check()?;
        let mut config = match &self.config_file {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| bad("config file", format!("{}: {e}", path.display())))?,
            None => zenoh::Config::default(),
        };
        let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
        let settings = [
            ("mode", "\"peer\"".to_string()),
            ("listen/endpoints", list(&self.listen)),
            ("connect/endpoints", list(&self.connect)),
            ("scouting/multicast/enabled", "false".into()),
            ("scouting/gossip/enabled", "false".into()),
            // A hardware node that is not up yet is retried soon, not after seconds.
            (
                "connect/retry",
                "{period_init_ms: 50, period_max_ms: 500, period_increase_factor: 2}".into(),
            ),
        ];
        for (key, value) in settings {
            config
                .insert_json5(key, &value)
                .map_err(|e| bad("config", format!("{key} = {value}: {e}")))?;
        }
        Ok(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn listen(e: &str, open: bool) -> Result<(), TransportError> {
        ZenohEndpoints {
            listen: vec![e.into()],
            open_network: open,
            ..ZenohEndpoints::default()
        }
        .check()
    }

    #[test]
    fn listening_beyond_loopback_needs_the_explicit_flag() {
        assert!(listen("tcp/127.0.0.1:7447", false).is_ok());
        assert!(listen("tcp/[::1]:7447", false).is_ok());
        assert!(listen("tcp/localhost:0", false).is_ok());
        for open in ["tcp/0.0.0.0:7447", "tcp/[::]:7447", "tcp/192.168.1.5:7447"] {
            let e = listen(open, false).unwrap_err().to_string();
            assert!(e.contains("--zenoh-open-network"), "{e}");
            assert!(listen(open, true).is_ok(), "{open}");
        }
    }

    #[test]
    fn connecting_to_another_host_is_allowed() {
        let e = ZenohEndpoints {
            connect: vec!["tcp/10.0.0.7:7447".into()],
            ..ZenohEndpoints::default()
        };
        assert!(e.check().is_ok());
    }

    #[test]
    fn bad_endpoints_say_what_is_wrong() {
        let e = listen("udp/127.0.0.1:7447", false).unwrap_err().to_string();
        assert!(e.contains("only tcp"), "{e}");
        let e = listen("tcp/127.0.0.1", false).unwrap_err().to_string();
        assert!(e.contains("tcp/HOST:PORT"), "{e}");
        let e = listen("tcp/127.0.0.1:99999", false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("port `99999`"), "{e}");
        let none = ZenohEndpoints::default().check().unwrap_err().to_string();
        assert!(none.contains("no endpoint"), "{none}");
    }

    #[test]
    fn the_config_is_peer_mode_without_scouting() {
        let c = ZenohEndpoints::hardware_default().config().expect("config");
        assert_eq!(c.get_json("mode").expect("mode"), "\"peer\"");
        assert_eq!(
            c.get_json("scouting/multicast/enabled").expect("multicast"),
            "false"
        );
        assert!(c
            .get_json("listen/endpoints")
            .expect("listen")
            .contains("127.0.0.1:7447"));
    }
}
