//! The remote side's iceoryx2 domain: a root directory and a file prefix of its own, so that the
//! controller it runs shares nothing with any other run on that host (on one test machine: no
//! path between the two sides but zenoh). The domain is an iceoryx2 configuration file that
//! the attaching process points `DFAV_IOX2_CONFIG` at for itself and its controller
//! (`bus::location`, docs/multi-user.md).

use crate::GatewayError;
use std::path::{Path, PathBuf};

/// Longest domain name. iceoryx2's event sockets live under the domain's root, and a Unix
/// socket path has at most 108 bytes: with `/tmp/dfav-domain-uid0-NAME/iox2/` and the prefix
/// `dfd_NAME_`, 19 characters still work and 20 do not (`ResourceCreationFailed`); 15 leaves
/// room for uids of up to five digits.
pub const MAX_NAME_LEN: usize = 15;

/// A domain: its directory (the iceoryx2 configuration, the fetched scenario, iceoryx2's root).
#[derive(Clone, Debug)]
pub struct Domain {
    pub name: String,
    pub dir: PathBuf,
    pub config_file: PathBuf,
}

/// A name usable in a path and a file prefix: 1-15 characters of [A-Za-z0-9_-].
pub fn validate_name(name: &str) -> Result<(), GatewayError> {
    let ok = !name.is_empty()
        && name.len() <= MAX_NAME_LEN
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(GatewayError::Usage {
            flag: "--domain",
            why: format!("`{name}`: use 1-{MAX_NAME_LEN} characters of [A-Za-z0-9_-]"),
        })
    }
}

/// The text of the domain's iceoryx2 configuration: root `root`, prefix `dfd_<name>_`.
pub fn iceoryx2_toml(name: &str, root: &Path) -> String {
    format!(
        "[global]\nroot-path = \"{}/\"\nprefix = \"dfd_{name}_\"\n",
        root.display()
    )
}

impl Domain {
    /// Make (or reuse) domain `name` of user `uid` under `base` (the system's temp directory):
    /// `<base>/dfav-domain-uid<uid>-<name>/`, mode 0700.
    pub fn create(name: &str, base: &Path, uid: u32) -> Result<Domain, GatewayError> {
        use std::os::unix::fs::DirBuilderExt;
        validate_name(name)?;
        let dir = base.join(format!("dfav-domain-uid{uid}-{name}"));
        let io = |path: &Path, e: std::io::Error| GatewayError::io(path, e);
        std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(&dir)
            .map_err(|e| io(&dir, e))?;
        let config_file = dir.join("iceoryx2.toml");
        std::fs::write(&config_file, iceoryx2_toml(name, &dir.join("iox2")))
            .map_err(|e| io(&config_file, e))?;
        Ok(Domain {
            name: name.to_string(),
            dir,
            config_file,
        })
    }

    pub fn scenario_file(&self) -> PathBuf {
        self.dir.join("scenario.toml")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert!(validate_name("bench-1_a").is_ok());
        for bad in ["", "a/b", "a b", &"x".repeat(16)] {
            let e = validate_name(bad).unwrap_err();
            assert!(e.to_string().starts_with("--domain: "), "{e}");
        }
    }

    #[test]
    fn a_domain_is_an_iceoryx2_location_of_its_own() {
        let base = std::env::temp_dir().join(format!("dfav-domain-test-{}", std::process::id()));
        let d = Domain::create("t1", &base, 1000).unwrap();
        let loc =
            bus::location::Location::resolve(Some(d.config_file.clone().into_os_string()), 1000)
                .unwrap();
        assert_eq!(loc.root(), d.dir.join("iox2"));
        assert_eq!(loc.prefix(), "dfd_t1_");
        let _ = std::fs::remove_dir_all(base);
    }
}
