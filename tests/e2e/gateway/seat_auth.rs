//! The remote seat behind zenoh's own authentication (docs/remote.md, "Authentication"), with
//! real credentials made by the test: user/password (a dictionary on the sim side) and mutual
//! TLS (a CA, a server and a client certificate made with the openssl CLI). A seat with
//! credentials flies; a client without them, or with wrong ones, cannot even open a session; a
//! second client with valid credentials is refused the held seat by name. A non-loopback
//! endpoint without authentication is refused unless --zenoh-insecure.

use super::python;
use crate::common::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn write(path: &Path, text: &str) -> PathBuf {
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    path.to_path_buf()
}

fn start_run(out: &Path, id: &str, ep: &str, config: &Path) -> Child {
    dfav()
        .args([
            "run",
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--run-id",
            id,
        ])
        .args([
            "--duration",
            "5",
            "--remote",
            "controller",
            "--zenoh-listen",
            ep,
        ])
        .arg("--zenoh-config")
        .arg(config)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("dfav run starts")
}

/// The test seat over zenoh with `config` (None: no credentials at all).
fn seat(id: &str, ep: &str, config: Option<&Path>, name: &str, timeout: &str) -> Child {
    seat_with(id, ep, config, name, timeout, &[])
}

/// [`seat`] with more arguments of the test seat.
fn seat_with(
    id: &str,
    ep: &str,
    config: Option<&Path>,
    name: &str,
    timeout: &str,
    extra: &[&str],
) -> Child {
    let mut c = Command::new(python());
    c.arg(repo().join("tests/seats/controller_under_test.py"))
        .args([id, "--connect", ep, "--name", name, "--timeout", timeout])
        .args(extra);
    if let Some(f) = config {
        c.arg("--config").arg(f);
    }
    c.stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python starts")
}

fn said(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn wait_joined(out: &Path, name: &str) {
    let log = out.join("logs/controller.log");
    let t0 = Instant::now();
    let needle = format!("remote seat {name} joined");
    loop {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        if text.contains(&needle) {
            return;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "`{needle}` never came: {text}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A held, authenticated seat: `refused` clients cannot open a session at all, `taken` ones
/// (valid credentials) are refused the seat by the holder's name, and the run flies the holder.
fn only_the_holder_flies(
    test: &str,
    ep: &str,
    sim: &Path,
    holder: &Path,
    refused: &[Option<&Path>],
    taken: &Path,
) {
    let out = out_dir(test);
    let id = format!("{test}-{}", std::process::id());
    let mut run = start_run(&out, &id, ep, sim);
    let stderr = run.stderr.take().unwrap();
    let drained = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut std::io::BufReader::new(stderr), &mut s);
        s
    });
    // The holder stops at step 100 until the other claims are answered (lockstep: the run waits
    // for it), so that the run cannot end before them however slow they are.
    let resume = out.join("resume");
    let holder_args = [
        "--pause-at-step",
        "100",
        "--resume-on",
        resume.to_str().unwrap(),
    ];
    let first = seat_with(&id, ep, Some(holder), "bench-board", "60", &holder_args);
    wait_joined(&out, "bench-board");
    for config in refused {
        let o = seat(&id, ep, *config, "no-credentials", "3")
            .wait_with_output()
            .unwrap();
        let s = said(&o);
        assert_eq!(o.status.code(), Some(3), "{config:?}: {s}");
        // zenoh's own log lines come first, on stdout; the seat's verdict is the last line.
        let last = String::from_utf8_lossy(&o.stdout)
            .lines()
            .last()
            .unwrap_or_default()
            .to_string();
        assert!(
            last.starts_with("RunNotFound:") && last.contains("did not accept a zenoh session"),
            "{config:?}: {s}"
        );
    }
    let o = seat(&id, ep, Some(taken), "second-board", "10")
        .wait_with_output()
        .unwrap();
    let s = said(&o);
    assert_eq!(o.status.code(), Some(3), "{s}");
    assert!(
        s.contains("SeatTaken:") && s.contains("held by bench-board"),
        "{s}"
    );
    std::fs::write(&resume, b"").unwrap();
    let first = first.wait_with_output().unwrap();
    let status = run.wait().unwrap();
    assert!(
        status.success(),
        "{}\n{}",
        drained.join().unwrap(),
        said(&first)
    );
    assert!(first.status.success(), "{}", said(&first));
    let r = report(&out);
    assert!(r.completed);
    let remote = r.remote_seat().expect("reliability.remote_seat");
    assert_eq!(remote.holder.as_deref(), Some("bench-board"), "{remote}");
    assert_eq!(remote.refused_claims, 1, "{remote}");
    assert_no_processes_of(&id);
}

#[test]
fn user_and_password_admit_the_holder_and_refuse_the_rest() {
    let dir = out_dir("auth_usrpwd_files");
    let users = write(&dir.join("users.txt"), "board:b0ard-pw\nspare:sp4re-pw\n");
    let sim = write(
        &dir.join("sim.json5"),
        &format!(
            "{{ transport: {{ auth: {{ usrpwd: {{ dictionary_file: \"{}\" }} }} }} }}",
            users.display()
        ),
    );
    let client = |name: &str, user: &str, pw: &str| {
        write(
            &dir.join(name),
            &format!(
                "{{ transport: {{ auth: {{ usrpwd: {{ user: \"{user}\", password: \"{pw}\" }} }} }} }}"
            ),
        )
    };
    let holder = client("board.json5", "board", "b0ard-pw");
    let wrong = client("wrong.json5", "board", "guessed");
    let spare = client("spare.json5", "spare", "sp4re-pw");
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    only_the_holder_flies(
        "auth_usrpwd",
        &ep,
        &sim,
        &holder,
        &[None, Some(&wrong)],
        &spare,
    );
}

/// `openssl ARGS` in `dir`, or the test fails with what it said.
fn openssl(dir: &Path, args: &[&str]) {
    let o = Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the openssl CLI (needed to make the test's certificates)");
    assert!(o.status.success(), "openssl {args:?}: {}", said(&o));
}

/// A key and a certificate for `who` (CN `cn`) signed by the test's CA, with the X.509 v3
/// extensions of the file `ext` (webpki refuses v1 certificates): `who.key`, `who.pem`.
fn signed(dir: &Path, who: &str, cn: &str, ext: &str) {
    let (key, csr, pem) = (
        format!("{who}.key"),
        format!("{who}.csr"),
        format!("{who}.pem"),
    );
    let subject = format!("/CN={cn}");
    openssl(
        dir,
        &[
            "req", "-newkey", "rsa:2048", "-nodes", "-keyout", &key, "-out", &csr, "-subj",
            &subject,
        ],
    );
    let signing = "x509 -req -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -extfile";
    let mut args: Vec<&str> = signing.split(' ').collect();
    args.extend([ext, "-in", &csr, "-out", &pem]);
    openssl(dir, &args);
}

/// A CA (`ca.pem`), a server certificate for localhost and 127.0.0.1 (`server.*`) and client
/// certificates for `clients` (`NAME.*`, CN NAME), all made here with the openssl CLI.
fn certificates(dir: &Path, clients: &[&str]) {
    openssl(
        dir,
        &[
            "req",
            "-x509",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-days",
            "2",
            "-keyout",
            "ca.key",
            "-out",
            "ca.pem",
            "-subj",
            "/CN=dfav test CA",
        ],
    );
    write(
        &dir.join("server.ext"),
        "basicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth\nsubjectAltName=DNS:localhost,IP:127.0.0.1\n",
    );
    write(
        &dir.join("client.ext"),
        "basicConstraints=CA:FALSE\nextendedKeyUsage=clientAuth\n",
    );
    signed(dir, "server", "localhost", "server.ext");
    for c in clients {
        signed(dir, c, c, "client.ext");
    }
}

#[test]
fn mutual_tls_admits_the_holder_and_refuses_a_client_without_a_certificate() {
    let dir = out_dir("auth_mtls_files");
    certificates(&dir, &["board", "spare"]);
    let p = |f: &str| dir.join(f).display().to_string();
    let sim = write(
        &dir.join("sim.json5"),
        &format!(
            "{{ transport: {{ link: {{ tls: {{ root_ca_certificate: \"{}\", listen_private_key: \"{}\", \
             listen_certificate: \"{}\", enable_mtls: true }} }} }} }}",
            p("ca.pem"), p("server.key"), p("server.pem")
        ),
    );
    let client = |name: &str, key: Option<&str>| {
        let cert = key.map_or(String::new(), |k| {
            format!(
                ", connect_private_key: \"{}\", connect_certificate: \"{}\"",
                p(&format!("{k}.key")),
                p(&format!("{k}.pem"))
            )
        });
        write(
            &dir.join(name),
            &format!(
                "{{ transport: {{ link: {{ tls: {{ root_ca_certificate: \"{}\", enable_mtls: true{cert} }} }} }} }}",
                p("ca.pem")
            ),
        )
    };
    let holder = client("board.json5", Some("board"));
    let no_cert = client("nocert.json5", None);
    let spare = client("spare.json5", Some("spare"));
    let ep = format!("tls/localhost:{}", free_port());
    only_the_holder_flies("auth_mtls", &ep, &sim, &holder, &[Some(&no_cert)], &spare);
}

#[test]
fn a_non_loopback_endpoint_without_authentication_is_refused_unless_insecure() {
    let out = out_dir("auth_insecure");
    let ep = format!("tcp/0.0.0.0:{}", free_port());
    let o = dfav()
        .args(["run", &scenario("hover-step.toml"), "--no-bridge"])
        .args(["--remote", "controller", "--zenoh-listen", &ep, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", said(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&ep)
            && err.contains("nothing authenticates")
            && err.contains("--zenoh-insecure"),
        "{err}"
    );
    // The gateway's own check says yes to the same endpoint with --zenoh-insecure, and to a
    // dictionary of users.
    let gateway = Path::new(env!("CARGO_BIN_EXE_dfav")).with_file_name("dfav-gateway");
    let check = |extra: &[&str]| {
        Command::new(&gateway)
            .args(["check-listen", "--zenoh-listen", &ep])
            .args(extra)
            .output()
            .unwrap()
    };
    assert!(check(&["--zenoh-insecure"]).status.success());
    let users = write(&out.join("users.txt"), "board:pw\n");
    let cfg = write(
        &out.join("sim.json5"),
        &format!(
            "{{ transport: {{ auth: {{ usrpwd: {{ dictionary_file: \"{}\" }} }} }} }}",
            users.display()
        ),
    );
    let o = check(&["--zenoh-config", cfg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", said(&o));
}
