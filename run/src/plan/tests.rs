//! The plan of a run as a function of its request: which processes start, with which
//! arguments, and which requests are refused before anything starts.

use super::*;
use crate::pmqos::PmQos;
use crate::request::RemoteRequest;

/// `dfav run` with no flag but a fixed wait (so that nothing samples the machine's load).
fn request() -> RunArgs {
    RunArgs {
        scenario: ScenarioArgs::default(),
        out: None,
        mode: None,
        wait: WaitRequest::Fixed(WaitStrategy::Event),
        force: false,
        no_bridge: false,
        connect: None,
        spawn: false,
        viewer_bind: None,
        save: None,
        live_every: None,
        segment_secs: None,
        run_id: None,
        pin: None,
        rt: false,
        pm_qos: PmQos::Auto,
        process_args: vec![],
        json: false,
        inject: vec![],
        external: vec![],
        external_timeout: 10.0,
        restart_on_failure: vec![],
        remote: RemoteRequest::default(),
        prestart: false,
        resident: false,
        replay_inputs: None,
        replay_from: None,
    }
}

fn planned(args: &RunArgs, link_on: bool) -> Vec<ProcessPlan> {
    processes(
        args,
        &ProcessContext {
            run_id: "r1",
            out: Path::new("/runs/r1"),
            mode: TimingMode::Lockstep,
            wait: WaitStrategy::Event,
            link_on,
        },
    )
}

fn names(ps: &[ProcessPlan]) -> Vec<&'static str> {
    ps.iter().map(|p| p.name).collect()
}

fn args_of<'a>(ps: &'a [ProcessPlan], name: &str) -> &'a [String] {
    &ps.iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no {name} in {:?}", names(ps)))
        .args
}

fn strs(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

const COMMON: [&str; 9] = [
    "--run-id",
    "r1",
    "--scenario",
    "/runs/r1/scenario.toml",
    "--mode",
    "lockstep",
    "--wait",
    "event",
    "--die-with-parent",
];

#[test]
fn a_plain_run_starts_four_processes_in_order_with_their_common_arguments() {
    let ps = planned(&request(), false);
    assert_eq!(
        names(&ps),
        ["supervisor", "controller", "viewer-bridge", "plant"]
    );
    let binaries: Vec<_> = ps.iter().map(|p| p.binary).collect();
    assert_eq!(
        binaries,
        [
            "dfav-supervisor",
            "dfav-controller",
            "dfav-viewer-bridge",
            "dfav-plant"
        ]
    );
    assert_eq!(args_of(&ps, "supervisor"), strs(&COMMON));
    assert_eq!(args_of(&ps, "controller"), strs(&COMMON));
    let mut plant = strs(&COMMON);
    plant.extend(strs(&[
        "--expect",
        "supervisor,controller,recorder,viewer-bridge",
        "--flow-control",
        "recorder,viewer-bridge",
    ]));
    assert_eq!(args_of(&ps, "plant"), plant);
}

#[test]
fn the_bridge_gets_only_the_run_id_the_scenario_and_its_own_options() {
    let mut args = request();
    args.connect = Some(String::new());
    args.spawn = true;
    args.live_every = Some(5);
    args.segment_secs = Some(2.5);
    args.pin = Some("viewer-bridge=0".into());
    args.process_args = strs(&["--fifo", "80"]);
    let ps = planned(&args, false);
    assert_eq!(
        args_of(&ps, "viewer-bridge"),
        strs(&[
            "--run-id",
            "r1",
            "--scenario",
            "/runs/r1/scenario.toml",
            "--save",
            "/runs/r1/recording.rrd",
            "--connect",
            "--spawn",
            "--live-every",
            "5",
            "--segment-secs",
            "2.5",
        ])
    );
    // The extra process arguments go to the others.
    assert_eq!(
        args_of(&ps, "plant")[9..12],
        strs(&["--fifo", "80", "--expect"])
    );
    assert_eq!(args_of(&ps, "supervisor")[9..], strs(&["--fifo", "80"]));
}

#[test]
fn the_bridge_saves_where_told_and_connects_to_a_given_url() {
    let mut args = request();
    args.save = Some("/elsewhere/x.rrd".into());
    args.connect = Some("rerun+http://10.0.0.2:9876/proxy".into());
    let ps = planned(&args, false);
    assert_eq!(
        args_of(&ps, "viewer-bridge")[4..],
        strs(&[
            "--save",
            "/elsewhere/x.rrd",
            "--connect",
            "rerun+http://10.0.0.2:9876/proxy"
        ])
    );
}

#[test]
fn no_bridge_leaves_it_out_of_the_processes_and_the_plants_expectations() {
    let mut args = request();
    args.no_bridge = true;
    let ps = planned(&args, false);
    assert_eq!(names(&ps), ["supervisor", "controller", "plant"]);
    assert_eq!(
        args_of(&ps, "plant")[9..],
        strs(&[
            "--expect",
            "supervisor,controller,recorder",
            "--flow-control",
            "recorder"
        ])
    );
}

#[test]
fn pinning_gives_each_pinned_process_its_core_and_extra_arguments_follow() {
    let mut args = request();
    args.no_bridge = true;
    args.pin = Some("plant=1,controller=0,launcher=0".into());
    args.process_args = strs(&["--mlock"]);
    let ps = planned(&args, false);
    let mut sup = strs(&COMMON);
    sup.push("--mlock".into());
    assert_eq!(args_of(&ps, "supervisor"), sup);
    let mut ctl = strs(&COMMON);
    ctl.extend(strs(&["--cpu", "0", "--mlock"]));
    assert_eq!(args_of(&ps, "controller"), ctl);
    assert_eq!(
        args_of(&ps, "plant")[9..12],
        strs(&["--cpu", "1", "--mlock"])
    );
    assert_eq!(pinned_cpu(args.pin.as_deref(), "launcher"), Some(0));
    assert_eq!(pinned_cpu(args.pin.as_deref(), "supervisor"), None);
    // A text that does not parse pins nothing (args_check refused it already).
    assert_eq!(pinned_cpu(Some("plant=x"), "plant"), None);
}

#[test]
fn injections_go_to_the_process_that_applies_them() {
    let mut args = request();
    args.no_bridge = true;
    args.inject = [
        "drop:state:7",
        "drop:mode:3",
        "drop:command:5",
        "corrupt-command@1.5",
        "mute:controller@2:250",
        "order-stuck",
        "kill:controller@3",
    ]
    .iter()
    .map(|s| Fault::parse(s).unwrap())
    .collect();
    let ps = planned(&args, false);
    assert_eq!(
        args_of(&ps, "controller")[9..],
        strs(&[
            "--drop-every",
            "5",
            "--corrupt-command-at",
            "1.5",
            "--mute",
            "2:250",
            "--order-stuck"
        ])
    );
    assert_eq!(
        args_of(&ps, "supervisor")[9..],
        strs(&["--drop-every", "3"])
    );
    // The plant's own options come first, its injections last; the kill is the launcher's.
    let plant = args_of(&ps, "plant");
    assert_eq!(plant[plant.len() - 2..], strs(&["--drop-every", "7"]));
    assert!(!plant.iter().any(|a| a.contains("kill")));
}

/// A replay of a run recorded with the link on is the plant's too: it integrates the recorded
/// start inputs and arrivals to the end, and the controller still answers with the trace.
#[test]
fn a_replay_of_a_run_with_the_link_on_is_the_plants_too() {
    let mut args = request();
    args.no_bridge = true;
    args.replay_inputs = Some("/runs/old/trace.csv".into());
    let ps = planned(&args, true);
    assert_eq!(
        args_of(&ps, "controller")[9..],
        strs(&["--replay", "/runs/old/trace.csv"])
    );
    let plant = args_of(&ps, "plant");
    assert_eq!(
        plant[plant.len() - 4..],
        strs(&[
            "--replay-inputs",
            "/runs/old/trace.csv",
            "--replay-until",
            "inf"
        ])
    );
}

#[test]
fn a_replay_with_the_link_off_is_the_controllers_alone() {
    let mut args = request();
    args.no_bridge = true;
    args.replay_inputs = Some("/runs/old/trace.csv".into());
    let ps = planned(&args, false);
    assert_eq!(
        args_of(&ps, "controller")[9..],
        strs(&["--replay", "/runs/old/trace.csv"])
    );
    assert_eq!(
        args_of(&ps, "plant")[9..],
        strs(&[
            "--expect",
            "supervisor,controller,recorder",
            "--flow-control",
            "recorder"
        ])
    );
}

#[test]
fn a_what_if_replay_has_the_plant_integrate_the_inputs_up_to_its_time() {
    let mut args = request();
    args.replay_inputs = Some("t.csv".into());
    args.replay_from = Some(2.5);
    for link_on in [false, true] {
        assert_eq!(
            replay_args(&args, bus::Role::Plant, link_on),
            strs(&["--replay-inputs", "t.csv", "--replay-until", "2.5"])
        );
        assert!(replay_args(&args, bus::Role::Controller, link_on).is_empty());
        assert!(replay_args(&args, bus::Role::Supervisor, link_on).is_empty());
    }
    args.replay_inputs = None;
    assert!(replay_args(&args, bus::Role::Plant, true).is_empty());
}

#[test]
fn external_seats_are_left_out_but_still_expected_by_the_plant() {
    let mut args = request();
    args.no_bridge = true;
    args.external = vec![bus::Role::Controller, bus::Role::Supervisor];
    let ps = planned(&args, false);
    assert_eq!(names(&ps), ["plant"]);
    assert_eq!(
        args_of(&ps, "plant")[9..11],
        strs(&["--expect", "supervisor,controller,recorder"])
    );
}

#[test]
fn a_controller_restarted_on_failure_makes_the_plant_await_it() {
    let mut args = request();
    args.no_bridge = true;
    args.restart_on_failure = vec!["controller".into()];
    let ps = planned(&args, false);
    assert_eq!(args_of(&ps, "plant").last().unwrap(), "--await-restart");
}

#[test]
fn a_remote_controller_is_served_by_the_gateway() {
    let mut args = request();
    args.no_bridge = true;
    args.remote.remote = Some("controller".into());
    args.remote.zenoh_listen = vec!["tcp/127.0.0.1:7447".into()];
    let ps = planned(&args, false);
    let c = ps.iter().find(|p| p.name == "controller").unwrap();
    assert_eq!(c.binary, crate::children::GATEWAY);
    let mut want = strs(&["seat"]);
    want.extend(strs(&COMMON));
    want.extend(strs(&["--zenoh-listen", "tcp/127.0.0.1:7447"]));
    assert_eq!(c.args, want);
}

fn refusal(e: PlanError) -> String {
    e.to_string()
}

#[test]
fn external_settings_refuse_what_cannot_be_done_to_an_external_seat_naming_the_flag() {
    let mut args = request();
    args.external_timeout = 0.0;
    let e = refusal(external_settings(&args).unwrap_err());
    assert_eq!(
        e,
        "--external-timeout: 0: expected a positive number of seconds"
    );
    args.external_timeout = f64::NAN;
    assert!(external_settings(&args).is_err());
    args.external_timeout = 2.5;
    assert_eq!(
        external_settings(&args).unwrap(),
        std::time::Duration::from_millis(2500)
    );

    args.external = vec![bus::Role::Controller];
    args.restart_on_failure = vec!["controller".into()];
    let e = refusal(external_settings(&args).unwrap_err());
    assert!(
        e.starts_with("--external: --restart-on-failure controller:"),
        "{e}"
    );

    args.restart_on_failure.clear();
    for spec in [
        "corrupt-command@1",
        "mute:controller@1:10",
        "drop:command:4",
    ] {
        args.inject = vec![Fault::parse(spec).unwrap()];
        let e = refusal(external_settings(&args).unwrap_err());
        assert!(
            e.starts_with(&format!("--external: --inject {spec}:")),
            "{e}"
        );
    }
    // Kill and stall are the launcher's (signals by pid), and a drop at another publisher is
    // another process's.
    for spec in ["kill:controller@1", "stall:controller@1:10", "drop:state:4"] {
        args.inject = vec![Fault::parse(spec).unwrap()];
        assert!(external_settings(&args).is_ok(), "{spec}");
    }
}

#[test]
fn contradictory_flags_are_refused_before_anything_is_planned() {
    let mut args = request();
    args.no_bridge = true;
    args.spawn = true;
    let e = Plan::new(args).unwrap_err();
    assert!(matches!(e, PlanError::Args(_)), "{e:?}");
    assert_eq!(
        e.to_string(),
        "--no-bridge cannot be used with --spawn: that option belongs to the viewer-bridge, which --no-bridge does not start"
    );

    let mut args = request();
    args.rt = true;
    args.mode = Some(TimingMode::Lockstep);
    let e = Plan::new(args).unwrap_err().to_string();
    assert!(
        e.starts_with("--rt cannot be used with --mode lockstep"),
        "{e}"
    );

    let mut args = request();
    args.pin = Some("plnt=0".into());
    let e = Plan::new(args).unwrap_err().to_string();
    assert!(e.starts_with("--pin plnt=0: "), "{e}");

    let mut args = request();
    args.remote.zenoh_listen = vec!["tcp/127.0.0.1:7447".into()];
    let e = Plan::new(args).unwrap_err();
    assert!(matches!(e, PlanError::Remote(_)), "{e:?}");
    assert!(e.to_string().starts_with("--zenoh-listen"), "{e}");

    let mut args = request();
    args.run_id = Some("no spaces/here".into());
    args.out = Some("/nonexistent/dfav-plan-test".into());
    assert!(matches!(Plan::new(args).unwrap_err(), PlanError::RunId(_)));
}

#[test]
fn a_plan_of_the_built_in_mission_with_the_link_on_replays_in_the_plant() {
    let mut args = request();
    args.no_bridge = true;
    args.run_id = Some("plan-test".into());
    args.out = Some("/nonexistent/plan-test".into());
    args.scenario.sets = vec!["link.delay=0.002".into()];
    args.scenario.duration = Some(1.5);
    args.replay_inputs = Some("/runs/old/trace.csv".into());
    args.external = vec![bus::Role::Supervisor, bus::Role::Supervisor];
    args.pin = Some("launcher=0".into());
    let plan = Plan::new(args).unwrap();
    assert_eq!(plan.origin, "built-in mission");
    assert_eq!(plan.scenario.duration, 1.5);
    assert_eq!(plan.mode, TimingMode::Lockstep);
    assert_eq!(plan.wait, WaitStrategy::Event);
    assert_eq!(plan.run_id, "plan-test");
    assert_eq!(plan.launcher_cpu, Some(0));
    assert_eq!(plan.pm_qos_cpus, None);
    assert_eq!(plan.external, [bus::Role::Supervisor]);
    assert_eq!(
        plan.trace_file(),
        Path::new("/nonexistent/plan-test/trace.csv")
    );
    assert_eq!(names(&plan.processes), ["controller", "plant"]);
    assert_eq!(
        args_of(&plan.processes, "controller")[..4],
        strs(&[
            "--run-id",
            "plan-test",
            "--scenario",
            "/nonexistent/plan-test/scenario.toml"
        ])
    );
    let plant = args_of(&plan.processes, "plant");
    assert_eq!(
        plant[plant.len() - 4..],
        strs(&[
            "--replay-inputs",
            "/runs/old/trace.csv",
            "--replay-until",
            "inf"
        ])
    );
    assert_eq!(
        args_of(&plan.processes, "controller")[9..],
        strs(&["--replay", "/runs/old/trace.csv"])
    );
}

#[test]
fn a_bad_override_is_a_scenario_error() {
    let mut args = request();
    args.scenario.sets = vec!["no.such.key=1".into()];
    assert!(matches!(
        Plan::new(args).unwrap_err(),
        PlanError::Scenario(_)
    ));
}

#[test]
fn prestart_refuses_what_a_sweeps_run_does_not_use_naming_the_flag() {
    let mut args = request();
    args.no_bridge = true;
    args.out = Some("/runs/p".into());
    args.run_id = Some("p1".into());

    let mut auto = args.clone();
    auto.wait = WaitRequest::Auto;
    let e = prestart_frame(&auto).unwrap_err().to_string();
    assert!(e.starts_with("--prestart: needs a fixed --wait"), "{e}");

    let with = |f: &dyn Fn(&mut RunArgs)| {
        let mut a = args.clone();
        f(&mut a);
        prestart_frame(&a).unwrap_err().to_string()
    };
    type Change<'a> = &'a dyn Fn(&mut RunArgs);
    let cases: [(&str, Change); 6] = [
        ("--mode realtime", &|a| a.mode = Some(TimingMode::Realtime)),
        ("no --no-bridge", &|a| a.no_bridge = false),
        ("--external", &|a| a.external = vec![bus::Role::Controller]),
        ("--restart-on-failure", &|a| {
            a.restart_on_failure = vec!["controller".into()]
        }),
        ("--inject", &|a| a.inject = vec![Fault::OrderStuck]),
        ("--json", &|a| a.json = true),
    ];
    for (flag, change) in cases {
        let e = with(change);
        assert!(
            e.starts_with(&format!("--prestart: not with {flag} (")),
            "{e}"
        );
    }
    let e = with(&|a| a.run_id = None);
    assert_eq!(e, "--prestart: needs --out and --run-id");
}

#[test]
fn a_prestart_frame_gates_every_process_and_a_resident_one_returns_to_the_gate() {
    let mut args = request();
    args.no_bridge = true;
    args.out = Some("/runs/p".into());
    args.run_id = Some("p1".into());
    args.wait = WaitRequest::Fixed(WaitStrategy::BusyPoll);
    args.pin = Some("launcher=1".into());
    args.replay_inputs = Some("t.csv".into());
    let frame = prestart_frame(&args).unwrap();
    assert_eq!(frame.run_id, "p1");
    assert_eq!(frame.launcher_cpu, Some(1));
    assert_eq!(
        names(&frame.processes),
        ["supervisor", "controller", "plant"]
    );
    for p in &frame.processes {
        assert_eq!(p.args[5], "lockstep");
        assert_eq!(p.args[7], "busy-poll");
        assert_eq!(p.args.last().unwrap(), GATE_FLAG, "{}", p.name);
    }
    // The scenario is not known yet: its link is taken off, the controller replays.
    assert_eq!(
        args_of(&frame.processes, "controller")[9..],
        strs(&["--replay", "t.csv", GATE_FLAG])
    );
    args.resident = true;
    let frame = prestart_frame(&args).unwrap();
    for p in &frame.processes {
        assert_eq!(
            p.args[p.args.len() - 2..],
            strs(&[GATE_FLAG, RESIDENT_FLAG])
        );
    }
}

#[test]
fn civil_dates_and_folder_names() {
    assert_eq!(civil_from_days(0), (1970, 1, 1));
    assert_eq!(civil_from_days(-1), (1969, 12, 31));
    assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    assert_eq!(civil_from_days(19_723), (2024, 1, 1));
    let stamp = utc_stamp();
    assert_eq!(stamp.len(), 15, "{stamp}");
    assert_eq!(&stamp[8..9], "-");
    assert_eq!(sanitize("wall climb #2"), "wall-climb--2");
    assert_eq!(
        sanitize("a very long scenario name indeed"),
        "a-very-long-scenario-nam"
    );
}
