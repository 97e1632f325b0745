//! Several users on one machine (docs/multi-user.md): root's runs and another uid's runs, one
//! after the other and at the same time, each in its own iceoryx2 location; and the error when a
//! location cannot be used names the path and why. The other uid is a number no account needs
//! (`setpriv --reuid N --regid N --clear-groups`), so these tests need root: not root, they fail.

use crate::common::*;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The lockstep run every test makes: 0.2 s of hover at 1 kHz, without the viewer.
const RUN: &[&str] = &["--mode", "lockstep", "--duration", "0.2", "--no-bridge"];

fn require_root() {
    let uid = nix::unistd::geteuid().as_raw();
    assert_eq!(
        uid, 0,
        "tests/e2e/multi_user.rs needs root (it is uid {uid}): it runs dfav as other uids with setpriv; \
         CI runs as root, run it as root too"
    );
    let setpriv = Command::new("setpriv").arg("--version").output();
    assert!(
        setpriv.as_ref().is_ok_and(|o| o.status.success()),
        "tests/e2e/multi_user.rs needs setpriv (util-linux): {setpriv:?}"
    );
}

/// A folder every uid can reach and write (the run's outputs of another uid go there, and the
/// scenario it reads). It is in the temporary directory, not in the checkout's target/: a clone
/// in a private folder (mode 0700, as many home directories are) is closed to other uids. It is
/// removed when the test ends, passed or failed.
fn shared_out(test: &str) -> SharedOut {
    let dir = std::env::temp_dir().join(format!("dfav-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).unwrap();
    assert!(
        reachable_by_all(&dir),
        "{} must be reachable by every uid (is TMPDIR private?)",
        dir.display()
    );
    SharedOut(dir)
}

/// The folder of [`shared_out`]; dropping it removes it.
struct SharedOut(PathBuf);

impl std::ops::Deref for SharedOut {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for SharedOut {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Can every user reach `path` (search its folders, read and run it)?
fn reachable_by_all(path: &Path) -> bool {
    let file_ok = std::fs::metadata(path).is_ok_and(|m| m.mode() & 0o005 == 0o005);
    file_ok
        && path
            .ancestors()
            .skip(1)
            .all(|d| std::fs::metadata(d).is_ok_and(|m| m.mode() & 0o001 != 0))
}

/// The dfav launcher another uid can run: the built one, or (when a folder above it is closed
/// to other users) a copy of the launcher and the loop's process binaries beside each other, in
/// the test's shared folder `out`.
fn dfav_for_others(out: &Path) -> PathBuf {
    let built = PathBuf::from(env!("CARGO_BIN_EXE_dfav"));
    if reachable_by_all(&built) {
        return built;
    }
    let dir = out.join("bin");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    let from = built.parent().unwrap();
    for bin in ["dfav", "dfav-plant", "dfav-supervisor", "dfav-controller"] {
        let to = dir.join(bin);
        if to.exists() {
            continue;
        }
        std::fs::copy(from.join(bin), &to).unwrap_or_else(|e| {
            panic!("copy {bin} for another uid: {e} (build with `cargo build --workspace --bins`)")
        });
        std::fs::set_permissions(&to, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    dir.join("dfav")
}

/// `dfav run hover-step RUN --run-id ID --out OUT/NAME` as `uid` (None: this process's).
fn dfav_run(
    uid: Option<u32>,
    out: &Path,
    name: &str,
    run_id: &str,
    env: &[(&str, &Path)],
) -> Command {
    // The scenario is copied where every uid can read it.
    let scenario_copy = out.join("hover-step.toml");
    if !scenario_copy.exists() {
        std::fs::copy(scenario("hover-step.toml"), &scenario_copy).unwrap();
        std::fs::set_permissions(&scenario_copy, std::fs::Permissions::from_mode(0o644)).unwrap();
    }
    let mut cmd = match uid {
        None => dfav(),
        Some(uid) => {
            let mut c = Command::new("setpriv");
            c.arg(format!("--reuid={uid}"))
                .arg(format!("--regid={uid}"))
                .arg("--clear-groups")
                .arg("--")
                .arg(dfav_for_others(out))
                // HOME stays root's otherwise: the run needs none, but give it one it may use.
                .env("HOME", out);
            c
        }
    };
    cmd.arg("run")
        .arg(&scenario_copy)
        .args(RUN)
        .args(["--run-id", run_id, "--out"])
        .arg(out.join(name))
        .env_remove(bus::location::CONFIG_ENV);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd
}

fn text(o: &Output) -> String {
    format!(
        "status {}\nstdout: {}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The run succeeded and its report is the whole 0.2 s in lockstep, written by `uid`.
fn assert_complete(o: &Output, out: &Path, run_id: &str, uid: u32) {
    assert!(o.status.success(), "run {run_id} as uid {uid}: {}", text(o));
    let r = report(out);
    assert_eq!(r.run_id, run_id);
    assert!(r.completed, "{run_id}: {}", r.exit_reason);
    assert_eq!(r.failure, None);
    assert_eq!(r.timing_mode, "lockstep");
    assert_eq!(r.steps, 201, "0.2 s at 1 kHz, both ends");
    let owner = std::fs::metadata(out.join("report.json")).unwrap().uid();
    assert_eq!(owner, uid, "report.json of {run_id} written by uid {uid}");
}

/// The per-user root of `uid` exists, is its own, and kept no node or service of a finished run.
fn assert_own_root_left_clean(uid: u32) {
    let root = PathBuf::from(format!("/tmp/iceoryx2-uid{uid}"));
    let meta = std::fs::metadata(&root).unwrap_or_else(|e| panic!("{}: {e}", root.display()));
    assert_eq!(meta.uid(), uid, "{} is owned by uid {uid}", root.display());
    for sub in ["nodes", "services"] {
        let left: Vec<_> = std::fs::read_dir(root.join(sub))
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert!(left.is_empty(), "{}/{sub} kept {left:?}", root.display());
    }
}

#[test]
fn root_and_another_uid_run_one_after_the_other_and_at_once() {
    require_root();
    const UID: u32 = 64_201;
    let out = shared_out("multi_user_both");
    let pid = std::process::id();

    // Root first (its location is iceoryx2's default, /tmp/iceoryx2, mode 0750), then the other
    // uid: the order that failed when every user shared root's location.
    let id = format!("muroot{pid}");
    let o = dfav_run(None, &out, "root", &id, &[]).output().unwrap();
    assert_complete(&o, &out.join("root"), &id, 0);
    assert_left_nothing(&id);
    let id = format!("muuser{pid}");
    let o = dfav_run(Some(UID), &out, "user", &id, &[])
        .output()
        .unwrap();
    assert_complete(&o, &out.join("user"), &id, UID);
    assert_own_root_left_clean(UID);

    // Both at once, with the same run id: the same service names, in two locations.
    let id = format!("musame{pid}");
    let root_run = dfav_run(None, &out, "root-together", &id, &[])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let user_run = dfav_run(Some(UID), &out, "user-together", &id, &[])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let root_out = root_run.wait_with_output().unwrap();
    let user_out = user_run.wait_with_output().unwrap();
    assert_complete(&root_out, &out.join("root-together"), &id, 0);
    assert_complete(&user_out, &out.join("user-together"), &id, UID);
    assert_left_nothing(&id);
    assert_own_root_left_clean(UID);
}

#[test]
fn an_unusable_location_is_named_with_its_owner_and_mode() {
    require_root();
    const UID: u32 = 64_202;
    let out = shared_out("multi_user_denied");
    let pid = std::process::id();

    // A root directory this uid cannot write, given by an iceoryx2 configuration file.
    let locked = out.join("locked-bus");
    std::fs::create_dir(&locked).unwrap();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o750)).unwrap();
    let config = out.join("iceoryx2.toml");
    std::fs::write(
        &config,
        format!("[global]\nroot-path = \"{}/\"\n", locked.display()),
    )
    .unwrap();
    std::fs::set_permissions(&config, std::fs::Permissions::from_mode(0o644)).unwrap();
    let env = [(bus::location::CONFIG_ENV, config.as_path())];
    let o = dfav_run(Some(UID), &out, "locked", &format!("mulock{pid}"), &env)
        .output()
        .unwrap();
    assert!(
        !o.status.success(),
        "a run in a locked location: {}",
        text(&o)
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    // The launcher's recorder joins first; name no role, the run's first failure is the one said.
    let expected = format!(
        ": {} exists and is not writable by uid {UID} (owner 0, mode 0750); iceoryx2: ",
        locked.display()
    );
    assert!(
        stderr.contains("cannot create the iceoryx2 node for ") && stderr.contains(&expected),
        "expected `{expected}` in: {stderr}"
    );
    assert!(
        stderr.contains(&format!("DFAV_IOX2_CONFIG={}", config.display())),
        "the location's origin in: {stderr}"
    );

    // The per-user location taken by another user (here root) before this uid's first run.
    let squatted = PathBuf::from(format!("/tmp/iceoryx2-uid{UID}"));
    let _ = std::fs::remove_dir_all(&squatted);
    std::fs::create_dir(&squatted).unwrap();
    std::fs::set_permissions(&squatted, std::fs::Permissions::from_mode(0o755)).unwrap();
    let o = dfav_run(Some(UID), &out, "squatted", &format!("musquat{pid}"), &[])
        .output()
        .unwrap();
    std::fs::remove_dir_all(&squatted).unwrap();
    assert!(
        !o.status.success(),
        "a run in a squatted location: {}",
        text(&o)
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    let expected = format!(
        "{} is owned by uid 0 (mode 0755), not by uid {UID}",
        squatted.display()
    );
    assert!(
        stderr.contains(&expected),
        "expected `{expected}` in: {stderr}"
    );

    // A configuration file that does not exist.
    let missing = out.join("missing.toml");
    let env = [(bus::location::CONFIG_ENV, missing.as_path())];
    let o = dfav_run(Some(UID), &out, "missing", &format!("mumiss{pid}"), &env)
        .output()
        .unwrap();
    assert!(
        !o.status.success(),
        "a run with a missing config: {}",
        text(&o)
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    let expected = format!(
        "iceoryx2 configuration file {} (DFAV_IOX2_CONFIG): cannot be read: No such file",
        missing.display()
    );
    assert!(
        stderr.contains(&expected),
        "expected `{expected}` in: {stderr}"
    );
}
