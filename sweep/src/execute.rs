//! Carrying a sweep out: refuse a bad sweep file before anything runs, run the points (a pool
//! of `--jobs` workers, each running one point's `dfav run` at a time), keep each finished
//! point, show progress, stop cleanly on Ctrl-C, and write the outputs; and `merge`.

use super::options::{MergeOptions, SweepOptions};
use super::results::{self, PointRecord, SummaryContext};
use super::runner::{self, RunWait, RunnerConfig, Running};
use super::spec::{self, Point, SweepSpec};
use super::store::{self, Manifest};
use super::{plot, SweepError};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// How often the progress line is printed when stderr is not a terminal.
const PROGRESS_LINE_EVERY: Duration = Duration::from_secs(5);

pub fn run(args: &SweepOptions) -> Result<ExitCode, SweepError> {
    let file = args.sweep.clone();
    let spec = SweepSpec::load(&file)?;
    let points = spec.points();
    spec.check_points(&points)?;
    let scenario_text = std::fs::read_to_string(&spec.scenario).unwrap_or_default();
    let fingerprint = spec.fingerprint(&scenario_text, &points);
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned());
        PathBuf::from("sweeps-out").join(stem.unwrap_or_else(|| "sweep".into()))
    });
    std::fs::create_dir_all(&out).map_err(|e| store::StoreError::Io(out.clone(), e))?;
    let out = out
        .canonicalize()
        .map_err(|e| store::StoreError::Io(out.clone(), e))?;
    let paths: Vec<String> = spec.paths().iter().map(|p| p.to_string()).collect();
    let manifest = Manifest {
        fingerprint: fingerprint.clone(),
        points: points.len(),
        paths: paths.clone(),
        sweep: file.display().to_string(),
        scenario: spec.scenario.display().to_string(),
    };
    let done = store::open(&out, &manifest, args.resume)?;
    let wanted: Vec<&Point> = points
        .iter()
        .filter(|p| args.shard.is_none_or(|(i, n)| p.index % n == i))
        .collect();
    let todo: Vec<&Point> = wanted
        .iter()
        .filter(|p| !done.iter().any(|r| r.run == p.index))
        .copied()
        .collect();
    let jobs = args.jobs.map(|j| j as usize).unwrap_or_else(|| {
        super::runner::default_jobs(std::thread::available_parallelism().map_or(1, |n| n.get()))
    });
    let cfg = RunnerConfig {
        exe: std::env::current_exe().map_err(SweepError::Executable)?,
        scenario: spec
            .scenario
            .canonicalize()
            .unwrap_or(spec.scenario.clone()),
        bridge: spec.bridge,
        tag: format!("sw{}", std::process::id()),
        runs_dir: out.join("runs"),
        keep_runs: args.keep_runs,
        iox2_config: sweep_iox2_config(&out),
        host: host_name(),
        wait: RunWait::choose(jobs),
        // The viewer-bridge takes options of its own that a resident run does not hold.
        prestart: !args.no_prestart && !spec.bridge,
    };
    eprintln!(
        "dfav sweep: {} point(s) of {}{}; {} to run, {} done already; {jobs} at once; results in {}",
        wanted.len(),
        points.len(),
        args.shard
            .map(|(i, n)| format!(" (shard {i}/{n})"))
            .unwrap_or_default(),
        todo.len(),
        wanted.len() - todo.len(),
        out.display()
    );
    eprintln!(
        "dfav sweep: every run with --wait {}{} ({}); {}",
        cfg.wait.wait,
        cfg.wait
            .pin
            .as_ref()
            .map(|p| format!(" --pin {p}"))
            .unwrap_or_default(),
        cfg.wait.reason,
        match (cfg.prestart, spec.bridge) {
            (true, _) => "each worker runs its points on one resident run (its launcher and processes started once)",
            (false, true) =>
                "each run started at its turn (runs with the viewer-bridge are not resident)",
            (false, false) => "each run started at its turn (--no-prestart)",
        }
    );
    let started = Instant::now();
    let (made, interrupted) = run_points(&spec, &cfg, &todo, jobs, &out)?;
    let wall = started.elapsed().as_secs_f64();
    if !args.keep_runs {
        let _ = std::fs::remove_dir(&cfg.runs_dir); // only if empty
    }
    let mut records = store::read_records(&out)?;
    records.retain(|r| wanted.iter().any(|p| p.index == r.run));
    let ctx = SummaryContext {
        sweep: &manifest.sweep,
        scenario: &manifest.scenario,
        fingerprint: &fingerprint,
        points: points.len(),
        wanted: wanted.len(),
        shard: args.shard,
        jobs,
        wall_time_s: wall,
        runs_made: made,
        interrupted,
    };
    write_outputs(&out, &paths, &records, &ctx, &file)?;
    if interrupted {
        eprintln!(
            "dfav sweep: stopped with {} of {} point(s) done; the same command with --resume continues",
            records.len(),
            wanted.len()
        );
        return Ok(ExitCode::from(130));
    }
    let failed = records.iter().filter(|r| r.exit != "ok").count();
    eprintln!(
        "dfav sweep: {} point(s) in {wall:.1} s ({:.2} runs/s), {failed} failed; {}/results.csv",
        records.len(),
        if wall > 0.0 { made as f64 / wall } else { 0.0 },
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Run `todo` on `jobs` workers; every finished point is saved at once. Returns the runs made
/// and whether an interrupt stopped the sweep.
fn run_points(
    spec: &SweepSpec,
    cfg: &RunnerConfig,
    todo: &[&Point],
    jobs: usize,
    out: &Path,
) -> Result<(usize, bool), SweepError> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|source| {
            SweepError::Signal {
                signal: sig,
                source,
            }
        })?;
    }
    let running = Running::default();
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<PointRecord>();
    let mut progress = Progress::new(todo.len());
    let mut made = 0;
    let mut save_error = None;
    std::thread::scope(|scope| {
        for worker in 0..jobs.min(todo.len()) {
            let tx = tx.clone();
            let (stop, next, running) = (&stop, &next, &running);
            let take = move || {
                if stop.load(Ordering::SeqCst) {
                    return None;
                }
                todo.get(next.fetch_add(1, Ordering::SeqCst)).copied()
            };
            // A run the interrupt reached is not a result: --resume runs it again.
            let keep = move |record| !stop.load(Ordering::SeqCst) && tx.send(record).is_ok();
            if cfg.prestart {
                scope.spawn(move || resident_worker(spec, cfg, running, worker, take, keep));
            } else {
                scope.spawn(move || {
                    while let Some(p) = take() {
                        let values = p.values.iter().map(spec::cell_value).collect();
                        let record =
                            runner::run_point(cfg, p.index, &spec.sets(p), values, running);
                        if !keep(record) {
                            return;
                        }
                    }
                });
            }
        }
        drop(tx);
        let mut forwarded = false;
        loop {
            if stop.load(Ordering::SeqCst) && !forwarded {
                running.signal_all(nix::sys::signal::Signal::SIGINT);
                forwarded = true;
                progress.note("stopping: waiting for the runs in flight to end");
            }
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok(record) => {
                    made += 1;
                    progress.done(record.exit != "ok");
                    if let Err(e) = store::save(out, &record) {
                        save_error.get_or_insert(e);
                        stop.store(true, Ordering::SeqCst);
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => progress.tick(),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
    progress.finish();
    if let Some(e) = save_error {
        return Err(e.into());
    }
    Ok((made, stop.load(Ordering::SeqCst)))
}

/// One worker of a sweep with a resident run: its launcher, recorder and processes are started
/// once and run point after point (docs/sweeps.md, "Start-up cost"). A resident run that cannot
/// take another point (a process of the run failed) is replaced by a new one for the next.
fn resident_worker<'a>(
    spec: &SweepSpec,
    cfg: &RunnerConfig,
    running: &Running,
    worker: usize,
    take: impl Fn() -> Option<&'a Point>,
    keep: impl Fn(PointRecord) -> bool,
) {
    // Run folders are removed by a thread of the worker's, while the next point runs.
    let (remove, removals) = mpsc::channel::<PathBuf>();
    let remover = std::thread::spawn(move || {
        for dir in removals {
            let _ = std::fs::remove_dir_all(dir);
        }
    });
    let mut generation = 0;
    let mut resident = None;
    while let Some(p) = take() {
        let values = p.values.iter().map(spec::cell_value).collect();
        let run = resident.get_or_insert_with(|| {
            generation += 1;
            runner::start_resident(cfg, worker, generation, running)
        });
        let record = match run {
            Ok(run) => {
                let (record, goes_on) = run.run_point(cfg, p.index, &spec.sets(p), values);
                if !goes_on {
                    resident = None;
                }
                record
            }
            Err(why) => {
                let why = why.to_string();
                resident = None;
                runner::failed_record(cfg, p.index, values, why)
            }
        };
        if !cfg.keep_runs {
            let _ = remove.send(runner::run_dir(&cfg.runs_dir, p.index));
        }
        if !keep(record) {
            break;
        }
    }
    drop(resident);
    drop(remove);
    let _ = remover.join();
}

/// results.csv, summary.json and outcome.png of a folder's records.
fn write_outputs(
    out: &Path,
    paths: &[String],
    records: &[PointRecord],
    ctx: &SummaryContext,
    file: &Path,
) -> Result<(), SweepError> {
    store::write_file(out, "results.csv", &results::results_csv(paths, records))?;
    let summary = results::summary(ctx, records);
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default() + "\n";
    store::write_file(out, "summary.json", &text)?;
    if !records.is_empty() {
        let name = file.file_stem().map(|s| s.to_string_lossy().into_owned());
        let title = format!(
            "{}: outcome of {} run(s)",
            name.unwrap_or_default(),
            records.len()
        );
        plot::plot(&out.join("outcome.png"), &title, paths, records).map_err(SweepError::Plot)?;
    }
    Ok(())
}

/// `dfav sweep merge OUT DIR...`: the shards' points gathered into OUT, every point once.
pub fn merge(args: &MergeOptions) -> Result<ExitCode, SweepError> {
    let (manifest, records) = store::gather(&args.dirs)?;
    std::fs::create_dir_all(&args.out).map_err(|e| store::StoreError::Io(args.out.clone(), e))?;
    store::open(&args.out, &manifest, true)?;
    for r in &records {
        store::save(&args.out, r)?;
    }
    // The shards ran side by side: the merged sweep took as long as the longest.
    let (mut wall, mut made) = (0.0f64, 0);
    for dir in &args.dirs {
        let s: serde_json::Value = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
        wall = wall.max(s["wall_time_s"].as_f64().unwrap_or(0.0));
        made += s["wall_runs_made"].as_u64().unwrap_or(0) as usize;
    }
    let ctx = SummaryContext {
        sweep: &manifest.sweep,
        scenario: &manifest.scenario,
        fingerprint: &manifest.fingerprint,
        points: manifest.points,
        wanted: manifest.points,
        shard: None,
        jobs: 0,
        wall_time_s: wall,
        runs_made: made,
        interrupted: false,
    };
    write_outputs(
        &args.out,
        &manifest.paths,
        &records,
        &ctx,
        Path::new(&manifest.sweep),
    )?;
    eprintln!(
        "dfav sweep merge: {} point(s) from {} folder(s) into {}",
        records.len(),
        args.dirs.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The iceoryx2 location of the sweep's runs: unless `DFAV_IOX2_CONFIG` is set, a root on
/// tmpfs (/dev/shm). iceoryx2 fsyncs the files of every node and service it creates; on a disk
/// that is most of a short run's start-up (docs/sweeps.md, "Start-up cost"), on tmpfs it is free.
/// iceoryx2's own dead-node scans are off there: by default every node creation and removal
/// scans every node of the root, and every service open checks every node of the service, each
/// check formatting iceoryx2's whole configuration; a run's launcher removes what dead
/// processes left (`bus::cleanup_all_dead_nodes`) before its processes start, before a restart,
/// and after a run whose process did not end cleanly, which is all a sweep's runs need.
fn sweep_iox2_config(out: &Path) -> Option<PathBuf> {
    if std::env::var_os(bus::location::CONFIG_ENV).is_some_and(|v| !v.is_empty()) {
        return None;
    }
    if !Path::new("/dev/shm").is_dir() {
        return None;
    }
    let uid = nix::unistd::getuid().as_raw();
    let file = out.join("iceoryx2.toml");
    let text = format!(
        "# The iceoryx2 location of this sweep's runs (written by dfav sweep).\n[global]\nroot-path = \"/dev/shm/dfav-sweep-uid{uid}/\"\nprefix = \"iox2sw{uid}_\"\n\
         # Dead nodes are removed by each run's launcher (dfav run), not at every open.\n\
         [global.node]\ncleanup-dead-nodes-on-creation = false\ncleanup-dead-nodes-on-destruction = false\n\
         [global.service]\ncleanup-dead-nodes-on-open = false\n"
    );
    std::fs::write(&file, text).ok().map(|_| file)
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// A progress bar with ETA on a terminal, a line every few seconds otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    done: usize,
    failed: usize,
    started: Instant,
    last_line: Instant,
}

impl Progress {
    fn new(total: usize) -> Progress {
        let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
        let bar = tty.then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} runs ({per_sec}, ETA {eta}) {msg}",
            ) {
                bar.set_style(style);
            }
            bar.enable_steady_tick(Duration::from_millis(200));
            bar
        });
        Progress {
            bar,
            total,
            done: 0,
            failed: 0,
            started: Instant::now(),
            last_line: Instant::now(),
        }
    }

    fn done(&mut self, failed: bool) {
        self.done += 1;
        self.failed += usize::from(failed);
        if let Some(bar) = &self.bar {
            bar.inc(1);
            if self.failed > 0 {
                bar.set_message(format!("{} failed", self.failed));
            }
        }
        self.tick();
    }

    fn tick(&mut self) {
        if self.bar.is_some() || self.last_line.elapsed() < PROGRESS_LINE_EVERY {
            return;
        }
        self.last_line = Instant::now();
        let t = self.started.elapsed().as_secs_f64();
        let rate = self.done as f64 / t.max(1e-9);
        let eta = if rate > 0.0 {
            format!("{:.0} s", (self.total - self.done) as f64 / rate)
        } else {
            "?".into()
        };
        eprintln!(
            "dfav sweep: {}/{} runs, {} failed, {rate:.2} runs/s, ETA {eta}",
            self.done, self.total, self.failed
        );
    }

    fn note(&self, text: &str) {
        match &self.bar {
            Some(bar) => bar.println(format!("dfav sweep: {text}")),
            None => eprintln!("dfav sweep: {text}"),
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::sweep_iox2_config;

    #[test]
    fn the_sweeps_iceoryx2_config_is_on_tmpfs_without_iceoryx2s_dead_node_scans() {
        if std::env::var_os(bus::location::CONFIG_ENV).is_some_and(|v| !v.is_empty()) {
            panic!("unset {} to run this test", bus::location::CONFIG_ENV);
        }
        assert!(
            std::path::Path::new("/dev/shm").is_dir(),
            "this test needs /dev/shm"
        );
        let dir = std::env::temp_dir().join(format!("dfav-sweep-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = sweep_iox2_config(&dir).expect("a config file");
        let text = std::fs::read_to_string(&file).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        // The runs read it through bus::location (iceoryx2's own parser; tests/e2e/sweep.rs runs
        // with it): here, what it says.
        let config: toml::Value = toml::from_str(&text).expect("TOML");
        let global = &config["global"];
        let uid = nix::unistd::getuid().as_raw();
        assert_eq!(
            global["root-path"].as_str(),
            Some(format!("/dev/shm/dfav-sweep-uid{uid}/").as_str())
        );
        for (table, key) in [
            ("node", "cleanup-dead-nodes-on-creation"),
            ("node", "cleanup-dead-nodes-on-destruction"),
            ("service", "cleanup-dead-nodes-on-open"),
        ] {
            assert_eq!(global[table][key].as_bool(), Some(false), "{table}.{key}");
        }
    }
}
