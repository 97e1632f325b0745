//! The zenoh sessions of the two halves. The sim side is a zenoh peer listening on exactly the
//! endpoints it is given (`--zenoh-listen`); the remote side is a zenoh client that connects to
//! the given ones (`--zenoh-connect`) and listens nowhere. Multicast scouting and gossip are off
//! whatever the configuration file says: the halves find each other by their endpoints only, and
//! nothing is sent to or accepted from a multicast group. A `--zenoh-config` file (zenoh's JSON5
//! format) sets the rest: TLS, access control, timeouts (docs/remote.md has an example).

use crate::GatewayError;
use std::path::{Path, PathBuf};
use zenoh::{Config, Session, Wait};

/// Which half a session is for and where it listens or connects.
#[derive(Clone, Debug)]
pub enum Role {
    /// The sim side: a peer listening on these endpoints.
    Listen(Vec<String>),
    /// The remote side (or a bare client): a client connecting to these endpoints.
    Connect(Vec<String>),
}

/// The zenoh configuration of a session: `file` (if any) as it is, then the endpoints of
/// `role`, nothing else listening, no scouting by multicast or gossip.
pub fn config(role: &Role, file: Option<&Path>) -> Result<Config, GatewayError> {
    let mut c = match file {
        Some(f) => Config::from_file(f).map_err(|source| GatewayError::Config {
            file: f.to_path_buf(),
            source,
        })?,
        None => Config::default(),
    };
    let set = |c: &mut Config, key: &str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| GatewayError::zenoh(format!("setting {key} = {value}"), e))
    };
    let (mode, listen, connect, flag) = match role {
        Role::Listen(eps) => ("peer", eps.clone(), vec![], "--zenoh-listen"),
        Role::Connect(eps) => ("client", vec![], eps.clone(), "--zenoh-connect"),
    };
    for ep in listen.iter().chain(&connect) {
        check_endpoint(ep, flag)?;
    }
    set(&mut c, "mode", json_string(mode))?;
    set(&mut c, "listen/endpoints", json_list(&listen))?;
    set(&mut c, "connect/endpoints", json_list(&connect))?;
    set(&mut c, "scouting/multicast/enabled", "false".into())?;
    set(&mut c, "scouting/gossip/enabled", "false".into())?;
    if matches!(role, Role::Listen(_)) && !acl_enabled(&c) {
        set(&mut c, "access_control", SEAT_ACL.into())?;
    }
    Ok(c)
}

/// Does the configuration turn zenoh's access control on (its own rules, kept as they are)?
pub fn acl_enabled(c: &Config) -> bool {
    c.get_json("access_control/enabled")
        .is_ok_and(|v| v == "true")
}

/// The sim side's access control when the configuration has none: everything is allowed but
/// what would let another session read or forge the seat's holder. No Command, heartbeat or
/// seat token is forwarded to any other session (the holder's secret key stays between the
/// holder and the sim side), and no other session may publish State or Mode, declare a
/// queryable under `dfav/` (a fake claim or run description) or the sim side's own token.
pub const SEAT_ACL: &str = r#"{
  enabled: true,
  default_permission: "allow",
  rules: [
    { id: "seat-keys-stay-here", permission: "deny", flows: ["egress"],
      messages: ["put", "delete", "liveliness_token"],
      key_exprs: ["dfav/*/command/**", "dfav/*/beat/**", "dfav/*/alive/seat/**"] },
    { id: "no-forged-sim-side", permission: "deny", flows: ["ingress"],
      messages: ["put", "delete"],
      key_exprs: ["dfav/*/state", "dfav/*/mode"] },
    { id: "no-forged-queryables", permission: "deny", flows: ["ingress"],
      messages: ["declare_queryable"],
      key_exprs: ["dfav/**"] },
    { id: "no-forged-sim-token", permission: "deny", flows: ["ingress"],
      messages: ["liveliness_token"],
      key_exprs: ["dfav/*/alive/gateway"] },
  ],
  subjects: [{ id: "every-session" }],
  policies: [{ rules: ["seat-keys-stay-here", "no-forged-sim-side", "no-forged-queryables", "no-forged-sim-token"],
               subjects: ["every-session"] }],
}"#;

/// Is every endpoint of `listen` either on the loopback interface or authenticated by `c`
/// (user/password with a dictionary, or a `tls/` endpoint with mutual TLS)?
/// A sim side that anyone on the network can reach must know who connects: without that the
/// listen is refused unless `insecure` (`--zenoh-insecure`).
pub fn check_listen_security(
    listen: &[String],
    c: &Config,
    insecure: bool,
) -> Result<(), GatewayError> {
    let got = |key: &str| c.get_json(key).ok().filter(|v| v != "null" && v != "false");
    let usrpwd = got("transport/auth/usrpwd/dictionary_file").is_some();
    let mtls = got("transport/link/tls/enable_mtls").is_some()
        && got("transport/link/tls/root_ca_certificate").is_some();
    for ep in listen {
        let (proto, rest) = ep.split_once('/').unwrap_or((ep, ""));
        let address = rest.split(['?', '#']).next().unwrap_or_default();
        let local = is_loopback(address);
        let authenticated = usrpwd || (mtls && proto == "tls");
        if local || authenticated || insecure {
            continue;
        }
        return Err(GatewayError::Usage {
            flag: "--zenoh-listen",
            why: format!(
                "{ep} is reachable from other hosts and nothing authenticates who connects: give --zenoh-config with \
                 transport/auth/usrpwd (a dictionary_file) or a tls/ endpoint with enable_mtls (docs/remote.md, \
                 \"Authentication\"), or --zenoh-insecure to serve it to anyone who reaches the port"
            ),
        });
    }
    Ok(())
}

/// `127.0.0.1:7447`, `[::1]:7447`, `localhost:7447`: an address only this host reaches.
fn is_loopback(address: &str) -> bool {
    let host = match address.rsplit_once(':') {
        Some((h, port)) if port.chars().all(|c| c.is_ascii_digit()) => h,
        _ => address,
    };
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// An endpoint zenoh can parse (`tcp/127.0.0.1:7447`), named with its flag when it cannot.
pub fn check_endpoint(ep: &str, flag: &'static str) -> Result<(), GatewayError> {
    ep.parse::<zenoh::config::EndPoint>()
        .map(|_| ())
        .map_err(|e| GatewayError::Usage {
            flag,
            why: format!("`{ep}` is not a zenoh endpoint such as tcp/127.0.0.1:7447 ({e})"),
        })
}

/// Open a session with `config`.
pub fn open(config: Config, what: &str) -> Result<Session, GatewayError> {
    zenoh::open(config)
        .wait()
        .map_err(|e| GatewayError::zenoh(format!("cannot open the session {what}"), e))
}

/// The `--zenoh-config` file, checked to exist before anything starts.
pub fn config_file(file: Option<PathBuf>) -> Result<Option<PathBuf>, GatewayError> {
    if let Some(f) = &file {
        config(&Role::Connect(vec![]), Some(f))?;
    }
    Ok(file)
}

fn json_string(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

fn json_list(items: &[String]) -> String {
    serde_json::Value::Array(
        items
            .iter()
            .map(|s| serde_json::Value::String(s.clone()))
            .collect(),
    )
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sim_side_listens_only_where_told_and_never_scouts() {
        let c = config(&Role::Listen(vec!["tcp/127.0.0.1:7447".into()]), None).unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"peer\"");
        assert_eq!(
            c.get_json("listen/endpoints").unwrap().replace(' ', ""),
            "[\"tcp/127.0.0.1:7447\"]"
        );
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(c.get_json("scouting/gossip/enabled").unwrap(), "false");
    }

    #[test]
    fn the_remote_side_is_a_client_that_listens_nowhere() {
        let c = config(&Role::Connect(vec!["tcp/127.0.0.1:7447".into()]), None).unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"client\"");
        assert_eq!(
            c.get_json("listen/endpoints").unwrap().replace(' ', ""),
            "[]"
        );
    }

    #[test]
    fn a_bad_endpoint_names_its_flag() {
        let e = config(&Role::Listen(vec!["127.0.0.1:7447".into()]), None).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--zenoh-listen: `127.0.0.1:7447`"),
            "{e}"
        );
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn the_sim_side_keeps_the_seats_keys_to_itself_unless_told_otherwise() {
        let c = config(&Role::Listen(vec!["tcp/127.0.0.1:7447".into()]), None).unwrap();
        assert_eq!(c.get_json("access_control/enabled").unwrap(), "true");
        assert!(c
            .get_json("access_control/rules")
            .unwrap()
            .contains("dfav/*/command/**"));
        let client = config(&Role::Connect(vec!["tcp/127.0.0.1:7447".into()]), None).unwrap();
        assert!(!acl_enabled(&client));
    }

    #[test]
    fn only_loopback_listens_without_authentication() {
        let plain = Config::default();
        for ep in ["tcp/127.0.0.1:7447", "tcp/[::1]:7447", "tcp/localhost:7447"] {
            check_listen_security(&[ep.into()], &plain, false)
                .unwrap_or_else(|e| panic!("{ep}: {e}"));
        }
        for ep in ["tcp/0.0.0.0:7447", "tcp/192.168.10.1:7447", "tls/[::]:7447"] {
            let e = check_listen_security(&[ep.into()], &plain, false).unwrap_err();
            assert!(e.to_string().contains("--zenoh-insecure"), "{e}");
            assert_eq!(e.exit_code(), 2);
            check_listen_security(&[ep.into()], &plain, true).unwrap();
        }
        let mut usrpwd = Config::default();
        usrpwd
            .insert_json5(
                "transport/auth/usrpwd/dictionary_file",
                "\"/etc/dfav/users\"",
            )
            .unwrap();
        check_listen_security(&["tcp/0.0.0.0:7447".into()], &usrpwd, false).unwrap();
    }

    /// The configuration example of docs/remote.md is one zenoh accepts.
    #[test]
    fn the_documented_configuration_parses() {
        let doc = include_str!("../../docs/remote.md");
        let start = doc.find("```json5\n").expect("a json5 example") + "```json5\n".len();
        let end = start + doc[start..].find("```").unwrap();
        let c = Config::from_json5(&doc[start..end]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.get_json("access_control/enabled").unwrap(), "true");
    }
}
