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
        Some(f) => Config::from_file(f).map_err(|e| GatewayError::Config {
            file: f.to_path_buf(),
            why: e.to_string(),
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
    Ok(c)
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
