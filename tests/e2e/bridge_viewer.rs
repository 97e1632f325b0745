//! The viewer a bridge spawns (`--spawn`) listens on loopback unless asked otherwise: the real
//! bridge and the real `rerun` of `.venv` (scripts/setup-venv.sh).

use crate::bridge_support::*;

/// Processes whose command line contains `needle`: (pid, argv).
fn processes_with(needle: &str) -> Vec<(u32, Vec<String>)> {
    let mut found = vec![];
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(raw) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let argv: Vec<String> = raw
            .split(|b| *b == 0)
            .filter(|a| !a.is_empty())
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        if argv.iter().any(|a| a == needle) {
            found.push((pid, argv));
        }
    }
    found
}

/// Local addresses (hex, as in /proc/net/tcp*) of the sockets listening on `port`.
fn listeners(port: u16) -> Vec<String> {
    let mut v = vec![];
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        let Ok(text) = std::fs::read_to_string(table) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            // local_address is ADDR:PORT in hex; state 0A is LISTEN.
            if f.len() > 3 && f[3] == "0A" {
                if let Some((addr, p)) = f[1].split_once(':') {
                    if u16::from_str_radix(p, 16) == Ok(port) {
                        v.push(addr.to_string());
                    }
                }
            }
        }
    }
    v
}

/// Start a bridge with `--spawn` on a free port; the argv the bridge started its viewer with
/// and the listening sockets seen on that port while it ran. The `rerun` the bridge finds on
/// PATH is a shim that writes its argv to a file and execs the venv's `rerun`: a viewer without
/// a display exits within milliseconds, sooner than a watch of /proc can be sure to see it on a
/// loaded machine, and the file is there however short its life was.
fn spawned_viewer(test: &str, extra: &[&str]) -> (Vec<String>, Vec<String>) {
    use std::os::unix::fs::PermissionsExt;
    let dir = out_dir(test);
    let id = run_id(test);
    let scenario = write_scenario(&dir);
    let port = free_port();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let shim_dir = dir.join("shim");
    std::fs::create_dir_all(&shim_dir).unwrap();
    let shim = shim_dir.join("rerun");
    std::fs::write(
        &shim,
        format!(
            "#!/bin/sh\nprintf '%s\\n' \"$@\" > '{}/viewer-argv-'$$\nexec '{}' \"$@\"\n",
            dir.display(),
            venv_bin("rerun").display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&shim, std::fs::Permissions::from_mode(0o755)).unwrap();
    let path = format!(
        "{}:{}",
        shim_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let fake = FakeRun::join(&id);
    let rrd = dir.join("recording.rrd");
    let mut bridge = Command::new(bridge_exe())
        .args(["--run-id", &id, "--scenario"])
        .arg(&scenario)
        .args([
            "--save",
            rrd.to_str().unwrap(),
            "--connect",
            &url,
            "--spawn",
        ])
        .args(extra)
        .env("PATH", path)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the bridge starts");
    // Where a viewer can start (a display and a GPU), it listens: a thread watches the port's
    // sockets from before the spawn until the bridge is done.
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watch = {
        let done = done.clone();
        std::thread::spawn(move || {
            let mut socks: Vec<String> = vec![];
            let t0 = Instant::now();
            while !done.load(std::sync::atomic::Ordering::Relaxed)
                && t0.elapsed() < Duration::from_secs(60)
            {
                socks.extend(listeners(port));
                std::thread::sleep(Duration::from_millis(2));
            }
            socks
        })
    };
    wait_ready(&id, &mut bridge);
    fake.publish(200, 1000.0, true);
    let summary = finish(bridge, Duration::from_secs(60));
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    let socks = watch.join().unwrap();
    // A viewer that could start is still running: stop it.
    for (pid, _) in processes_with(&format!("--port={port}")) {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(pid as i32),
            nix::sys::signal::Signal::SIGTERM,
        );
    }
    assert_eq!(summary.steps_logged, Some(200), "{summary}");
    let spawns: Vec<Vec<String>> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("viewer-argv-"))
        .map(|e| {
            std::fs::read_to_string(e.path())
                .unwrap()
                .lines()
                .map(str::to_string)
                .collect()
        })
        .collect();
    // Rerun's spawn asks `rerun --version` first; the viewer is the one given the port.
    let port_arg = format!("--port={port}");
    let viewers: Vec<&Vec<String>> = spawns.iter().filter(|a| a.contains(&port_arg)).collect();
    assert_eq!(
        viewers.len(),
        1,
        "the bridge started one viewer on the stream's port {port}: {spawns:?}"
    );
    let argv = viewers[0].clone();
    (argv, socks)
}

#[test]
fn spawned_viewer_listens_on_loopback_unless_asked() {
    if rerun_venv("spawned_viewer_listens_on_loopback_unless_asked").is_none() {
        return;
    }
    let (argv, socks) = spawned_viewer("bind-default", &[]);
    let binds: Vec<&String> = argv.iter().filter(|a| a.starts_with("--bind")).collect();
    assert_eq!(binds, ["--bind=127.0.0.1"], "{argv:?}");
    // Where the viewer could start (a display and a GPU), its socket: 127.0.0.1 only.
    assert!(
        socks.iter().all(|a| a == "0100007F"),
        "listening on {socks:?}"
    );

    let (argv, socks) = spawned_viewer("bind-asked", &["--viewer-bind", "127.0.0.2"]);
    let binds: Vec<&String> = argv.iter().filter(|a| a.starts_with("--bind")).collect();
    assert_eq!(binds, ["--bind=127.0.0.2"], "{argv:?}");
    assert!(
        socks.iter().all(|a| a == "0200007F"),
        "listening on {socks:?}"
    );
}
