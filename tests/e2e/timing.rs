//! Realtime timing through the real processes: timing.csv, the catch-up after a stall, and the
//! CPU idle PM QoS held for a run and restored however it ends. No wall-clock thresholds: the
//! assertions are on counts an injected stall forces and on values read back from sysfs.

use crate::common::*;
use std::time::{Duration, Instant};

const HOVER: &str = "hover-step.toml";

/// One second of the hover scenario, no bridge: the run the trace comparisons repeat.
fn hover_1s_args() -> [String; 4] {
    [
        scenario(HOVER),
        "--duration".into(),
        "1".into(),
        "--no-bridge".into(),
    ]
}

/// timing.csv has one row per step, with every hop in realtime and none of the wake-up jitter in
/// lockstep (there is no deadline to miss).
#[test]
fn timing_csv_has_one_row_per_step() {
    for (mode, jitter_expected) in [("realtime", true), ("lockstep", false)] {
        let out = out_dir(&format!("timing_csv_{mode}"));
        let r = run_ok(
            &out,
            &[
                &scenario(HOVER),
                "--mode",
                mode,
                "--duration",
                "0.5",
                "--no-bridge",
            ],
        );
        let text = std::fs::read_to_string(out.join("timing.csv")).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(
            header,
            [
                "seq",
                "t",
                "jitter_us",
                "hop_state_us",
                "supervisor_compute_us",
                "hop_mode_us",
                "controller_compute_us",
                "hop_command_us",
                "loop_us",
                "plant_compute_us",
                "held",
                "lost",
                "failsafe",
                "misses"
            ]
        );
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len() as u64, r.steps, "{mode}");
        for (k, row) in rows.iter().enumerate() {
            assert_eq!(row.len(), header.len(), "{mode} row {k}");
            assert_eq!(row[0], k.to_string(), "{mode}: rows in step order");
        }
        // Every step but the last (whose Command k is reported in a State that never comes)
        // has its chain timing; the closed loop is at least the sum of its hops.
        for row in &rows[..rows.len() - 1] {
            if row[10] == "1" || row[11] == "1" {
                continue; // held or lost: no chain timing for that step
            }
            let v = |i: usize| row[i].parse::<f64>().unwrap();
            assert!(v(8) >= v(3) + v(5) + v(7) - 1e-3, "{mode}: {row:?}");
            assert!(v(9) >= 0.0);
        }
        let jitter_rows = rows.iter().filter(|r| !r[2].is_empty()).count();
        if jitter_expected {
            assert!(jitter_rows >= rows.len() - 1, "{mode}: {jitter_rows}");
        } else {
            assert_eq!(jitter_rows, 0, "{mode}: lockstep has no deadlines");
        }
    }
}

/// A plant stopped for 40 ms (SIGSTOP) wakes 40 periods late: it catches up step by step with
/// the controller's real commands, so the stall shows as late steps, not as held commands and a
/// failsafe (holding the last command over the whole catch-up would fly the failsafe for most
/// of it).
#[test]
fn a_stalled_plant_catches_up_with_real_commands() {
    let out = out_dir("timing_catch_up");
    let r = run_ok(
        &out,
        &[
            &scenario(HOVER),
            "--mode",
            "realtime",
            "--duration",
            "1.5",
            "--no-bridge",
            "--inject",
            "stall:plant@0.5:40",
        ],
    );
    let t = &r.timing;
    assert!(t.late_steps >= 30, "{t}");
    assert!(t.stalls >= 1, "{t}");
    // The stall's catch-up is the run of late steps in timing.csv that holds the moment the
    // launcher stopped the plant (report.json says when: on a loaded machine that can be well
    // after the 0.5 s asked for, and other, natural runs of late steps can be longer).
    let stopped_at = r.injections()[0]
        .sim_time_s
        .unwrap_or_else(|| panic!("the stall was applied: {}", r.reliability));
    assert!(stopped_at >= 0.5, "stopped at t = {stopped_at}");
    let text = std::fs::read_to_string(out.join("timing.csv")).unwrap();
    let rows: Vec<Vec<String>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let late = |r: &Vec<String>| r[2].parse::<f64>().is_ok_and(|j| j > 1000.0);
    let time = |r: &Vec<String>| r[1].parse::<f64>().unwrap();
    // Runs of late steps as [start, end) row ranges; the first that ends after the stop.
    let mut runs = vec![];
    let mut start = None;
    for (i, row) in rows.iter().enumerate() {
        match (late(row), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                runs.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    runs.extend(start.map(|s| (s, rows.len())));
    let &(first, end) = runs
        .iter()
        .find(|&&(_, e)| time(&rows[e - 1]) >= stopped_at)
        .unwrap_or_else(|| panic!("no late step after the stop at t = {stopped_at}"));
    let run = &rows[first..end];
    assert!(
        run.len() >= 30,
        "a 40 ms stall at t = {stopped_at}: {} late steps in a row",
        run.len()
    );
    let t_stall = time(&run[0]);
    assert!(
        t_stall <= stopped_at + 0.02,
        "the catch-up starts at the stop (t = {stopped_at}): t = {t_stall}"
    );
    let held = run.iter().filter(|r| r[10] == "1" || r[12] == "1").count();
    assert!(
        held * 4 <= run.len(),
        "{held} of the {} catch-up steps held the last command or flew the failsafe",
        run.len()
    );
}

fn resume_latency(cpu: usize) -> Option<String> {
    std::fs::read_to_string(format!(
        "/sys/devices/system/cpu/cpu{cpu}/power/pm_qos_resume_latency_us"
    ))
    .ok()
    .map(|s| s.trim().to_string())
}

fn writable(cpu: usize) -> bool {
    std::fs::OpenOptions::new()
        .write(true)
        .open(format!(
            "/sys/devices/system/cpu/cpu{cpu}/power/pm_qos_resume_latency_us"
        ))
        .is_ok()
}

/// `--pm-qos 0` keeps core 0 polling during a realtime run (report.json says so, sysfs shows
/// `n/a` while it runs) and restores the value at the end, and also after the launcher is
/// SIGKILLed (the guard process sees its pipe close). Only this test uses core 0's PM QoS.
/// Without write access to sysfs (not root) the run warns and goes on.
#[test]
fn pm_qos_is_held_for_the_run_and_restored_however_it_ends() {
    let cpu = 0;
    let Some(before) = resume_latency(cpu) else {
        panic!("no /sys/devices/system/cpu/cpu0/power/pm_qos_resume_latency_us on this machine");
    };
    let out = out_dir("timing_pm_qos");
    let args = [
        scenario(HOVER),
        "--mode".into(),
        "realtime".into(),
        "--duration".into(),
        "0.3".into(),
        "--no-bridge".into(),
        "--pm-qos".into(),
        cpu.to_string(),
    ];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    if !writable(cpu) {
        let o = run(&out, &args);
        assert!(o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--pm-qos 0 not applied"), "{err}");
        assert!(report(&out).timing.pm_qos.is_none());
        return;
    }
    let r = run_ok(&out, &args);
    assert_eq!(
        r.timing.pm_qos,
        Some(format!("cpu{cpu} n/a (was {before})")),
        "{}",
        r.timing
    );
    assert_eq!(
        resume_latency(cpu).unwrap(),
        before,
        "restored after the run"
    );

    // SIGKILL the launcher while it holds the core.
    let id = format!("timing-pmqos-{}", std::process::id());
    let long = [&args[..4], &["30", "--no-bridge", "--pm-qos", "0"]].concat();
    let mut child = spawn_run(&out, &id, &long);
    let t0 = Instant::now();
    while resume_latency(cpu).as_deref() != Some("n/a") {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "core {cpu} never held"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let t0 = Instant::now();
    while resume_latency(cpu).as_deref() != Some(before.as_str()) {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "core {cpu} left at {:?} after the launcher was killed",
            resume_latency(cpu)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_no_processes_of(&id);
}

/// Two runs holding the same core: the first to end leaves it held for the other, the last
/// restores the original (a shared ledger, not each run's own snapshot).
#[test]
fn two_runs_share_a_held_core_and_the_last_restores_it() {
    // Core 1 may be held by other realtime tests running now (pinned ones, `--pm-qos auto`):
    // this test only checks the end state once nothing dfav holds it, so it uses its own
    // ledger-visible pattern on core 1 with two overlapping runs.
    let cpu = 1;
    if !writable(cpu) {
        return; // covered by the test above: the warning path
    }
    let out_a = out_dir("timing_pm_qos_a");
    let out_b = out_dir("timing_pm_qos_b");
    let (id_a, id_b) = (
        format!("timing-share-a-{}", std::process::id()),
        format!("timing-share-b-{}", std::process::id()),
    );
    let base = |d: &'static str| -> Vec<String> {
        vec![
            scenario(HOVER),
            "--mode".into(),
            "realtime".into(),
            "--duration".into(),
            d.into(),
            "--no-bridge".into(),
            "--pm-qos".into(),
            cpu.to_string(),
        ]
    };
    let a = base("3");
    let b = base("0.5");
    let mut long = spawn_run(
        &out_a,
        &id_a,
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let t0 = Instant::now();
    while resume_latency(cpu).as_deref() != Some("n/a") {
        assert!(t0.elapsed() < Duration::from_secs(20), "core never held");
        std::thread::sleep(Duration::from_millis(20));
    }
    let short = spawn_run(
        &out_b,
        &id_b,
        &b.iter().map(String::as_str).collect::<Vec<_>>(),
    )
    .wait_with_output()
    .unwrap();
    assert!(short.status.success());
    assert_eq!(
        resume_latency(cpu).as_deref(),
        Some("n/a"),
        "the short run ended while the long one still holds the core"
    );
    assert!(long.wait().unwrap().success());
    let held = report(&out_a).timing.pm_qos;
    let original = held
        .as_deref()
        .and_then(|s| s.split("(was ").nth(1))
        .map(|s| s.trim_end_matches(')').to_string())
        .unwrap_or_else(|| panic!("{held:?}"));
    assert_ne!(original, "n/a", "the original is the system's value");
    // Other tests may hold core 1 right now; wait until no dfav guard holds it, then check.
    let t0 = Instant::now();
    while !processes_with("pm-qos-guard").is_empty() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(50));
    }
    if processes_with("pm-qos-guard").is_empty() {
        assert_eq!(resume_latency(cpu).unwrap(), original);
    }
}

/// `--rt` is realtime with the bench's placement: the loop on the last core with SCHED_FIFO 80
/// and mlockall (each option applied or warned about by name), and that core's PM QoS held.
#[test]
fn rt_preset_places_the_loop_like_the_bench() {
    let out = out_dir("timing_rt_preset");
    let r = run_ok(
        &out,
        &[&scenario(HOVER), "--rt", "--duration", "0.3", "--no-bridge"],
    );
    assert_eq!(r.timing_mode, "realtime");
    let last = std::thread::available_parallelism().map_or(1, |n| n.get()) - 1;
    let plant = r.processes.iter().find(|p| p.name == "plant").unwrap();
    let options = plant.options.join(" ");
    for o in [format!("cpu={last}"), "fifo=80".into(), "mlockall".into()] {
        assert!(options.contains(&o), "{o} not in {options}");
    }
    if writable(last) {
        assert_eq!(
            r.timing
                .pm_qos
                .as_deref()
                .map(|s| s.starts_with(&format!("cpu{last} n/a"))),
            Some(true),
            "{}",
            r.timing
        );
    }
}

/// Realtime changes when things happen, not what: a realtime run in which no step held a
/// command (late steps are caught up with real commands) has the lockstep run's trace, byte for
/// byte. (Seen here for the whole 25.84 s mission with `--rt`.) When this machine made the
/// plant hold a command, the traces may differ from that step on; the test then checks only
/// that both have every step.
#[test]
fn realtime_without_held_steps_reproduces_the_lockstep_trace() {
    let (rt, ls) = (out_dir("timing_rt_trace"), out_dir("timing_ls_trace"));
    let args = hover_1s_args();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let r = run_ok(&rt, &[&args[..], &["--rt"]].concat());
    run_ok(&ls, &args);
    let a = std::fs::read(rt.join("trace.csv")).unwrap();
    let b = std::fs::read(ls.join("trace.csv")).unwrap();
    let held = r.timing.held_steps;
    let failsafe = r.reliability.failsafe.steps;
    if held == 0 && failsafe == 0 {
        assert!(
            a == b,
            "realtime trace differs from lockstep without a held step"
        );
    } else {
        eprintln!("{held} held steps on this machine: traces not compared");
        let rows = |t: &[u8]| t.iter().filter(|&&c| c == b'\n').count();
        assert_eq!(rows(&a), rows(&b));
    }
}

/// Heartbeats stay off the realtime loop: a supervisor or controller beats "k handled" at once in
/// lockstep (the peers tell a lost message from a slow one by it) and not at all in realtime
/// (the step's message is the liveness signal); the realtime plant beats after its step, once
/// every 32 ms (every 32 steps at 1 kHz, 320 at 10 kHz). Over real iceoryx2 shared memory.
#[test]
fn heartbeats_stay_off_the_realtime_loop() {
    use bus::process::{realtime_beat_every, Heartbeat, PeerWatch, TimingMode};
    use bus::{Bus, Role};
    assert_eq!(realtime_beat_every(1000.0), 32);
    assert_eq!(realtime_beat_every(10_000.0), 320);
    assert_eq!(realtime_beat_every(100.0), 32, "at least 32 steps apart");
    assert_eq!(realtime_beat_every(f64::NAN), 32);

    let run_id = format!("beat{}", std::process::id());
    let supervisor = Bus::join(&run_id, Role::Supervisor).unwrap();
    let plant = Bus::join(&run_id, Role::Plant).unwrap();
    let mut supervisor_beats = PeerWatch::new(&plant, Role::Supervisor).unwrap();
    let mut plant_beats = PeerWatch::new(&supervisor, Role::Plant).unwrap();
    let mut heartbeat = Heartbeat::new(&supervisor).unwrap().paced(10_000.0);

    for k in [0, 32, 320, 641] {
        heartbeat.handled(k, TimingMode::Realtime);
    }
    supervisor_beats.poll();
    assert_eq!(
        supervisor_beats.step, None,
        "no realtime beat with the step"
    );
    heartbeat.handled(67, TimingMode::Lockstep);
    supervisor_beats.poll();
    assert_eq!(supervisor_beats.step, Some(67), "lockstep beats at once");

    let mut plant_heartbeat = Heartbeat::new(&plant).unwrap().paced(10_000.0);
    plant_heartbeat.after_step(5, TimingMode::Lockstep);
    plant_heartbeat.after_step(640, TimingMode::Lockstep);
    plant_beats.poll();
    assert_eq!(plant_beats.step, None, "lockstep: no beat after the step");
    for k in 1..640 {
        plant_heartbeat.after_step(k, TimingMode::Realtime);
        plant_beats.poll();
        let want = if k < 320 { None } else { Some(320) };
        assert_eq!(plant_beats.step, want, "after step {k}");
    }
    plant_heartbeat.after_step(640, TimingMode::Realtime);
    plant_beats.poll();
    assert_eq!(plant_beats.step, Some(640));
    assert_eq!(plant_beats.pid, std::process::id(), "a beat names its pid");
}

/// The recorder and the viewer-bridge read the log services, which the plant republishes once it
/// has Command k; the loop's own services have only the loop's receivers (State: supervisor and
/// controller; Mode: controller; Command: plant), so no observer adds a connection to the loop's
/// sends. A realtime run with the bridge saving its recording, over real iceoryx2.
#[test]
fn observers_read_the_log_services_not_the_loops() {
    use bus::{Bus, Role};
    let out = out_dir("timing-observers");
    let id = format!("timing-observers-{}", std::process::id());
    let mut child = spawn_run(
        &out,
        &id,
        &[
            &scenario("hover-step.toml"),
            "--mode",
            "realtime",
            "--duration",
            "4",
        ],
    );
    // Join once the run is recording (the launcher refuses a run id that has nodes already).
    let t0 = Instant::now();
    let rows = || std::fs::read_to_string(out.join("trace.csv")).map_or(0, |t| t.lines().count());
    while rows() < 200 {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the run never came up"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let bus = Bus::join(&id, Role::Recorder).unwrap();
    let (state, mode, command) = (
        bus.state().unwrap(),
        bus.mode().unwrap(),
        bus.command().unwrap(),
    );
    let (log_state, log_mode, log_command) = (
        bus.log_state().unwrap(),
        bus.log_mode().unwrap(),
        bus.log_command().unwrap(),
    );
    // Until the whole run is up: the plant publishes State and its log, both readers are there.
    while !(state.number_of_publishers() == 1
        && log_state.number_of_publishers() == 1
        && log_state.number_of_subscribers() == 2
        && command.number_of_subscribers() == 1)
    {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the run never came up: state {}/{}, log/state {}/{}",
            state.number_of_publishers(),
            state.number_of_subscribers(),
            log_state.number_of_publishers(),
            log_state.number_of_subscribers()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let during = [
        ("state", state.number_of_subscribers()),
        ("mode", mode.number_of_subscribers()),
        ("command", command.number_of_subscribers()),
        ("log/state", log_state.number_of_subscribers()),
        ("log/mode", log_mode.number_of_subscribers()),
        ("log/command", log_command.number_of_subscribers()),
    ];
    drop((state, mode, command, log_state, log_mode, log_command, bus));
    let status = child.wait().unwrap();
    assert!(status.success(), "the run failed: {status}");
    let want = [2, 1, 1, 2, 2, 2];
    for ((service, n), want) in during.iter().zip(want) {
        assert_eq!(*n, want, "subscribers of {service} while running");
    }
    // And every step whose Command reached the plant in time has its Mode and Command in the
    // trace, from the log; a late one is logged when it reaches the plant (after a stall of tens
    // of ms on the loaded machine, some of a held step's never do).
    let (header, rows) = trace(&out);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (est, law) = (col("est_mode"), col("law"));
    let (timing_header, timing_rows) = csv_rows(&out.join("timing.csv"));
    let held = timing_header.iter().position(|h| h == "held").unwrap();
    assert!(rows.len() >= 3900, "{} rows", rows.len());
    assert_eq!(rows.len(), timing_rows.len());
    let applied_without = rows
        .iter()
        .zip(&timing_rows)
        .filter(|(r, t)| (r[est].is_empty() || r[law].is_empty()) && t[held] != "1")
        .count();
    assert_eq!(
        applied_without, 0,
        "steps whose Command was applied but that have no Mode or Command in the trace"
    );
}

/// Busy-poll on one shared core (`bus::yield_order`): the plant paces by polling the clock and
/// the controller watches the core's round-robin. Over real iceoryx2: a receiver's polling wait
/// records its last empty poll (a sample already there leaves it alone); a realtime busy-poll run
/// with the bench's placement reports the controller's counters, each draw preceded by its
/// `WRONG_STEPS` steps out of order, and it still reproduces the lockstep trace when no step held
/// a command; an event run leaves the watch off.
#[test]
fn busy_poll_watches_the_cores_round_robin_and_keeps_the_loops_order() {
    use bus::yield_order::{out_of_order, WRONG_STEPS};
    use bus::{clock, Bus, Role, StateMsg, WaitStrategy};
    let run_id = format!("order{}", std::process::id());
    let plant = Bus::join(&run_id, Role::Plant).unwrap();
    let supervisor = Bus::join(&run_id, Role::Supervisor).unwrap();
    let rx = supervisor.state().unwrap().receiver(4).unwrap();
    let tx = plant.state().unwrap().sender().unwrap();
    tx.update_connections();
    assert_eq!(rx.last_empty_poll_ns(), 0, "no poll yet");
    let start = clock::now_ns();
    let deadline = start + 2_000_000;
    assert!(rx
        .recv_until(deadline, WaitStrategy::BusyPoll)
        .unwrap()
        .is_none());
    let idle = rx.last_empty_poll_ns();
    assert!(idle >= deadline, "the wait polled until its deadline");
    let stamp = clock::now_ns();
    tx.send(&StateMsg::default()).unwrap();
    let got = rx.recv_until(clock::now_ns() + 2_000_000, WaitStrategy::BusyPoll);
    assert!(got.unwrap().is_some());
    assert_eq!(
        rx.last_empty_poll_ns(),
        idle,
        "a sample already there: no empty poll"
    );
    assert!(!out_of_order(stamp, rx.last_empty_poll_ns()));
    let late = clock::now_ns();
    assert!(rx
        .recv_until(late, WaitStrategy::BusyPoll)
        .unwrap()
        .is_none());
    assert!(
        out_of_order(stamp, rx.last_empty_poll_ns()),
        "an empty poll after the stamp"
    );

    let (bp, ls, ev) = (
        out_dir("timing_busy_order"),
        out_dir("timing_busy_order_ls"),
        out_dir("timing_busy_order_ev"),
    );
    let args = hover_1s_args();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let busy = [
        "--mode",
        "realtime",
        "--wait",
        "busy-poll",
        "--pin",
        "plant=1,supervisor=1,controller=1,launcher=0",
    ];
    let r = run_ok(&bp, &[&args[..], &busy].concat());
    let order = &r.timing.busy_poll_order;
    let (wrong, redraws) = (order.steps_out_of_order, order.redraws);
    let steps = r.steps;
    assert!(wrong <= steps, "{order}");
    assert!(
        redraws * u64::from(WRONG_STEPS) <= wrong,
        "a draw follows {WRONG_STEPS} steps out of order: {order}"
    );
    run_ok(&ls, &args);
    let held = r.timing.held_steps;
    if held == 0 && r.reliability.failsafe.steps == 0 {
        assert!(
            std::fs::read(bp.join("trace.csv")).unwrap()
                == std::fs::read(ls.join("trace.csv")).unwrap(),
            "busy-poll realtime trace differs from lockstep without a held step"
        );
    }
    let e = run_ok(&ev, &[&args[..], &["--mode", "realtime"]].concat());
    assert_eq!(e.timing.busy_poll_order.steps_out_of_order, 0);
    assert_eq!(e.timing.busy_poll_order.redraws, 0);
}
