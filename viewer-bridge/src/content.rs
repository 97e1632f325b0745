//! What the bridge logs: entity paths, series, styles, and the per-batch columnar conversion.

use crate::geometry::{Part, Vehicle, FLAP_SCALE, FORCE_SCALE, N_STRIPS, P2};
use crate::pairing::StepRecord;
use model::signals::{flags, EventKind, Law, PlantMode};
use protocol::state_flags;
use rerun::components::{Color, Radius, TextLogLevel};
use rerun::{
    Arrows2D, LineStrips2D, Points2D, RecordingStream, RecordingStreamResult, Scalars, SeriesLines,
    SeriesPoints, TextDocument, TextLog, TimeColumn,
};
use std::collections::VecDeque;

/// Timelines.
pub const STEP: &str = "step";
pub const SIM_TIME: &str = "sim_time";

/// Entity paths.
pub mod paths {
    pub const BODY: &str = "scene/vehicle/body";
    pub const COM: &str = "scene/vehicle/com";
    pub const FEET: &str = "scene/vehicle/feet";
    pub const BUMPER: &str = "scene/vehicle/bumper";
    pub const CONTACTS: &str = "scene/contacts";
    pub const THRUST: &str = "scene/forces/thrust";
    pub const FLAP: &str = "scene/forces/flap";
    pub const WALL_REACTION: &str = "scene/forces/wall";
    pub const GROUND_REACTION: &str = "scene/forces/ground";
    pub const TRAIL: &str = "scene/trail";
    pub const GROUND: &str = "scene/ground";
    pub const WALL: &str = "scene/wall";
    pub const LEGEND: &str = "info/legend";
    pub const EVENTS_PLANT: &str = "events/plant";
    pub const EVENTS_SUPERVISOR: &str = "events/supervisor";
    pub const DEADLINE_MISSES: &str = "plots/timing/deadline_misses";
}

/// Run constants the content needs.
pub struct Context {
    pub run_id: String,
    pub scenario_name: String,
    pub vehicle: Vehicle,
    pub lambda_v: f64,
    /// Control period h (s).
    pub h: f64,
    pub wall_x: Option<f64>,
    pub initial_x: f64,
    pub phase_names: Vec<String>,
    /// The seats see a measured pose (`[sensors]`): its series are logged beside the truth.
    pub sensors_on: bool,
}

type Getter = fn(&StepRecord, &Context) -> Option<[f64; 3]>;

/// One time-series entity: up to three scalars per step (one series each).
pub struct Series {
    pub path: &'static str,
    pub names: &'static [&'static str],
    get: Getter,
}

fn us(ns: i64) -> Option<f64> {
    (ns >= 0).then_some(ns as f64 * 1e-3)
}

fn one(v: Option<f64>) -> Option<[f64; 3]> {
    v.map(|v| [v, 0.0, 0.0])
}

/// Every per-step time series. Series whose getter returns None for a step have no row there
/// (a Command that never came, a latency the plant did not measure).
pub const SERIES: &[Series] = &[
    Series {
        path: "plots/states/position",
        names: &["x [m]", "z [m]"],
        get: |r, _| Some([r.state.pose[0], r.state.pose[1], 0.0]),
    },
    Series {
        path: "plots/states/attitude",
        names: &["phi [rad]", "theta [rad]"],
        get: |r, _| Some([r.state.pose[2], r.state.theta, 0.0]),
    },
    Series {
        path: "plots/sensors/position",
        names: &["x measured [m]", "z measured [m]"],
        get: |r, c| {
            c.sensors_on
                .then_some([r.state.measured[0], r.state.measured[1], 0.0])
        },
    },
    Series {
        path: "plots/sensors/attitude",
        names: &["phi measured [rad]", "phid measured [rad/s]"],
        get: |r, c| {
            c.sensors_on
                .then_some([r.state.measured[2], r.state.measured[5], 0.0])
        },
    },
    Series {
        path: "plots/states/velocity",
        names: &["xd [m/s]", "zd [m/s]"],
        get: |r, _| Some([r.state.pose[3], r.state.pose[4], 0.0]),
    },
    Series {
        path: "plots/states/rates",
        names: &["phid [rad/s]", "thetad [rad/s]"],
        get: |r, _| Some([r.state.pose[5], r.state.thetad, 0.0]),
    },
    Series {
        path: "plots/states/contact",
        names: &["alpha [m]", "beta [m]"],
        get: |r, _| Some([r.state.alpha, r.state.beta, 0.0]),
    },
    Series {
        path: "plots/states/contact_rates",
        names: &["alphad [m/s]", "betad [m/s]"],
        get: |r, _| Some([r.state.alphad, r.state.betad, 0.0]),
    },
    Series {
        path: "plots/inputs/thrust",
        names: &["u_c commanded [N]", "u_M actual [N]"],
        get: |r, _| Some([r.state.u_m_cmd, r.state.u_m, 0.0]),
    },
    Series {
        path: "plots/inputs/flap",
        names: &["u_F"],
        get: |r, _| Some([r.state.u_f, 0.0, 0.0]),
    },
    Series {
        path: "plots/inputs/virtual",
        names: &["F1", "F2"],
        get: |r, _| r.command.map(|c| [c.f1, c.f2, 0.0]),
    },
    Series {
        path: "plots/forces/guards",
        names: &["F_X [N]", "F_Z [N]", "0"],
        get: |r, _| Some([r.state.f_x, r.state.f_z, 0.0]),
    },
    Series {
        path: "plots/forces/reactions",
        names: &["N wall [N]", "N_g ground [N]", "0"],
        get: |r, _| Some([r.state.n_wall, r.state.n_ground, 0.0]),
    },
    Series {
        path: "plots/tracking/position",
        names: &["x - x_r [m]", "z - z_r [m]", "0"],
        get: |r, _| r.command.map(|c| [c.err[0], c.err[1], 0.0]),
    },
    Series {
        path: "plots/tracking/wall",
        names: &["theta - theta_r [rad]", "beta - beta_r [m]", "0"],
        get: |r, _| r.command.map(|c| [c.err[2], c.err[3], 0.0]),
    },
    Series {
        path: "plots/adaptive/lambda",
        names: &["lambda_hat [N s/m]", "lambda_V true [N s/m]"],
        get: |r, c| r.command.map(|m| [m.lambda_hat, c.lambda_v, 0.0]),
    },
    Series {
        path: "plots/timing/hop_state_us",
        names: &["State hop [us]"],
        get: |r, _| one(us(r.state.timing.hop_state_ns)),
    },
    Series {
        path: "plots/timing/hop_mode_us",
        names: &["Mode hop [us]"],
        get: |r, _| one(us(r.state.timing.hop_mode_ns)),
    },
    Series {
        path: "plots/timing/hop_command_us",
        names: &["Command hop [us]"],
        get: |r, _| one(us(r.state.timing.hop_command_ns)),
    },
    Series {
        path: "plots/timing/loop_us",
        names: &["closed loop [us]"],
        get: |r, _| one(us(r.state.timing.loop_ns)),
    },
    Series {
        path: "plots/timing/supervisor_compute_us",
        names: &["supervisor compute [us]"],
        get: |r, _| one(us(r.state.timing.supervisor_compute_ns)),
    },
    Series {
        path: "plots/timing/controller_compute_us",
        names: &["controller compute [us]"],
        get: |r, _| one(us(r.state.timing.controller_compute_ns)),
    },
    Series {
        path: "plots/timing/plant_compute_us",
        names: &["plant compute [us]"],
        get: |r, _| one(us(r.state.timing.plant_compute_ns)),
    },
    Series {
        path: "plots/timing/wake_jitter_us",
        names: &["wake-up - deadline [us]"],
        get: |r, _| one(us(r.state.timing.wake_jitter_ns)),
    },
    Series {
        path: "plots/timing/period_jitter_us",
        names: &["State period - h [us]"],
        get: |r, c| one(r.period_ns.map(|p| p as f64 * 1e-3 - c.h * 1e6)),
    },
];

const PALETTE: [Color; 3] = [
    Color(rerun::datatypes::Rgba32::from_rgb(31, 119, 180)),
    Color(rerun::datatypes::Rgba32::from_rgb(255, 127, 14)),
    Color(rerun::datatypes::Rgba32::from_rgb(150, 150, 150)),
];

pub fn mode_color(mode: u32) -> Color {
    match PlantMode::from_u32(mode) {
        Some(PlantMode::L) => Color::from_rgb(120, 120, 120),
        Some(PlantMode::ToL) => Color::from_rgb(230, 140, 20),
        Some(PlantMode::FF) => Color::from_rgb(40, 110, 220),
        Some(PlantMode::SS) => Color::from_rgb(30, 160, 70),
        Some(PlantMode::SEP) => Color::from_rgb(150, 60, 200),
        Some(PlantMode::Fault) | Some(PlantMode::SING) | None => Color::from_rgb(220, 30, 30),
    }
}

fn mode_name(mode: u32) -> &'static str {
    PlantMode::from_u32(mode).map_or("?", PlantMode::name)
}

fn law_name(law: u32) -> &'static str {
    Law::from_u32(law).map_or("?", Law::name)
}

fn part_color(part: Part, mode: u32) -> Color {
    match part {
        Part::Body => mode_color(mode),
        Part::Leg => Color::from_rgb(70, 70, 70),
        Part::Bumper => Color::from_rgb(20, 20, 20),
        Part::Flap => Color::from_rgb(200, 60, 160),
    }
}

/// Log what does not change over the run: ground, wall, legend, series styles.
pub fn log_static(rec: &RecordingStream, ctx: &Context) -> RecordingStreamResult<()> {
    let reach = ctx.vehicle.p.foot.lateral.max(ctx.vehicle.p.bumper.lateral) * 4.0;
    let x_lo = ctx.initial_x.min(ctx.wall_x.unwrap_or(ctx.initial_x)) - 1.0 - reach;
    let x_hi = ctx.wall_x.map_or(ctx.initial_x + 1.0 + reach, |w| w + 0.1);
    rec.log_static(
        paths::GROUND,
        &LineStrips2D::new([[[x_lo as f32, 0.0], [x_hi as f32, 0.0]]])
            .with_colors([Color::from_rgb(110, 80, 40)])
            .with_radii([Radius::new_ui_points(2.0)]),
    )?;
    if let Some(w) = ctx.wall_x {
        rec.log_static(
            paths::WALL,
            &LineStrips2D::new([[[w as f32, 0.05], [w as f32, -3.0]]])
                .with_colors([Color::from_rgb(60, 60, 60)])
                .with_radii([Radius::new_ui_points(3.0)]),
        )?;
    }
    rec.log_static(
        paths::BODY,
        &LineStrips2D::update_fields().with_radii([Radius::new_scene_units(0.005)]),
    )?;
    rec.log_static(
        paths::COM,
        &Points2D::update_fields()
            .with_radii([Radius::new_scene_units(0.012)])
            .with_show_labels(true),
    )?;
    rec.log_static(
        paths::FEET,
        &Points2D::update_fields()
            .with_radii([Radius::new_scene_units(0.008)])
            .with_colors([Color::from_rgb(70, 70, 70)]),
    )?;
    rec.log_static(
        paths::BUMPER,
        &Points2D::update_fields()
            .with_radii([Radius::new_scene_units(0.008)])
            .with_colors([Color::from_rgb(20, 20, 20)]),
    )?;
    rec.log_static(
        paths::CONTACTS,
        &Points2D::update_fields()
            .with_radii([Radius::new_scene_units(0.014)])
            .with_colors([Color::from_rgb(230, 20, 20)]),
    )?;
    for (path, color) in [
        (paths::THRUST, Color::from_rgb(40, 110, 220)),
        (paths::FLAP, Color::from_rgb(200, 60, 160)),
        (paths::WALL_REACTION, Color::from_rgb(230, 20, 20)),
        (paths::GROUND_REACTION, Color::from_rgb(230, 20, 20)),
    ] {
        rec.log_static(
            path,
            &Arrows2D::update_fields()
                .with_colors([color])
                .with_radii([Radius::new_scene_units(0.004)]),
        )?;
    }
    rec.log_static(
        paths::TRAIL,
        &LineStrips2D::update_fields()
            .with_colors([Color::from_unmultiplied_rgba(40, 110, 220, 120)])
            .with_radii([Radius::new_ui_points(1.0)]),
    )?;
    for s in SERIES {
        rec.log_static(
            s.path,
            &SeriesLines::new()
                .with_names(s.names.iter().copied())
                .with_colors(PALETTE.iter().take(s.names.len()).copied()),
        )?;
    }
    rec.log_static(
        paths::DEADLINE_MISSES,
        &SeriesPoints::new()
            .with_names(["deadline misses (cumulative)"])
            .with_colors([Color::from_rgb(220, 30, 30)])
            .with_markers([rerun::components::MarkerShape::Cross])
            .with_marker_sizes([6.0]),
    )?;
    rec.log_static(paths::LEGEND, &TextDocument::from_markdown(legend(ctx)))?;
    Ok(())
}

fn legend(ctx: &Context) -> String {
    let p = &ctx.vehicle.p;
    format!(
        "# dfav run `{run}`: {name}\n\n\
         **Scene** (`scene/...`): x towards the wall, up is up (Rerun's 2D y axis is -z: hover values show -z).\n\
         Vehicle posed by (x, z, phi); body colour = plant mode (L grey, ToL orange, FF blue, SS green, SEP purple,\n\
         Fault/SING red); the label at the CoM reads `plant mode | law` (with the supervisor's estimate when it differs).\n\n\
         * thrust arrow along b from the CoM: **{fs} m per N** (u_M);\n\
         * flap-force arrow k_F u_M u_F along e at P_F = (0, -d): **{ff} m per N**;\n\
         * wall reaction N along -x at the bumper P1', ground reaction N_g up at the contact foot: **{fs} m per N**;\n\
         * red dots: contact points in contact; thin line: CoM trail (last 4 s).\n\n\
         Geometry: foot P1 = (+{fl}, -{fb}) m, bumper P1' = (+{bl}, -{bb}) m, flap point d = {d} m, wall x = {wall}.\n\n\
         **Plots** (`plots/...`): states, inputs (u_c vs u_M, u_F, virtual F1/F2), forces and guards (F_X, F_Z, N, N_g, with\n\
         zero lines), tracking errors, adaptive lambda_hat vs the true lambda_V = {lv} N s/m, timing (per-hop and closed-loop\n\
         latency, compute times, jitter in us; deadline misses as red crosses).\n\n\
         **Events** (`events/...`): plant truth (modes, located events) and supervisor decisions (estimate, law, phase, flags).\n\
         Timelines: `sim_time` (simulation time) and `step` (control step k).\n",
        run = ctx.run_id,
        name = ctx.scenario_name,
        fs = FORCE_SCALE,
        ff = FLAP_SCALE,
        fl = p.foot.lateral,
        fb = p.foot.below,
        bl = p.bumper.lateral,
        bb = p.bumper.below,
        d = p.d,
        wall = ctx.wall_x.map_or("none".to_string(), |w| format!("{w} m")),
        lv = ctx.lambda_v,
    )
}

/// Seconds of simulation time between trail samples, trail length and trail update period.
const TRAIL_SAMPLE_S: f64 = 0.01;
const TRAIL_LEN: usize = 400;
const TRAIL_ROW_S: f64 = 0.05;

/// Per-stream memory between batches: what was last seen (for change detection), the trail.
#[derive(Default)]
pub struct Memory {
    prev_state: Option<protocol::StateMsg>,
    prev_mode: Option<protocol::ModeMsg>,
    trail: VecDeque<P2>,
    next_trail_sample: f64,
    next_trail_row: f64,
    misses: Option<u64>,
}

fn times<'a>(recs: impl Iterator<Item = &'a StepRecord> + Clone) -> Vec<TimeColumn> {
    vec![
        TimeColumn::new_sequence(STEP, recs.clone().map(|r| r.seq() as i64)),
        TimeColumn::new_duration_secs(SIM_TIME, recs.map(|r| r.state.t)),
    ]
}

fn set_time(rec: &RecordingStream, k: u64, t: f64) {
    rec.set_time_sequence(STEP, k as i64);
    rec.set_duration_secs(SIM_TIME, t);
}

/// Log one batch of consecutive records (columnar, one chunk per entity) and their events.
pub fn log_batch(
    rec: &RecordingStream,
    ctx: &Context,
    mem: &mut Memory,
    batch: &[StepRecord],
) -> RecordingStreamResult<()> {
    if batch.is_empty() {
        return Ok(());
    }
    let all = times(batch.iter());
    log_series(rec, ctx, batch, &all)?;
    log_scene(rec, ctx, mem, batch, &all)?;
    for r in batch {
        if r.notable {
            log_events(rec, ctx, mem, r)?;
        }
        mem.prev_state = Some(r.state);
        if r.mode.is_some() {
            mem.prev_mode = r.mode;
        }
    }
    log_deadline_misses(rec, mem, batch)
}

fn log_series(
    rec: &RecordingStream,
    ctx: &Context,
    batch: &[StepRecord],
    all: &[TimeColumn],
) -> RecordingStreamResult<()> {
    let mut rows: Vec<&StepRecord> = Vec::with_capacity(batch.len());
    let mut values: Vec<f64> = Vec::with_capacity(batch.len() * 3);
    for s in SERIES {
        let width = s.names.len();
        rows.clear();
        values.clear();
        for r in batch {
            if let Some(v) = (s.get)(r, ctx) {
                rows.push(r);
                values.extend_from_slice(&v[..width]);
            }
        }
        if rows.is_empty() {
            continue;
        }
        let index = if rows.len() == batch.len() {
            all.to_vec()
        } else {
            times(rows.iter().copied())
        };
        let n = rows.len();
        rec.send_columns(
            s.path,
            index,
            Scalars::new(values.iter().copied()).columns(std::iter::repeat_n(width, n))?,
        )?;
    }
    Ok(())
}

fn arrows(
    rec: &RecordingStream,
    path: &str,
    all: &[TimeColumn],
    items: impl Iterator<Item = Option<(P2, P2)>>,
) -> RecordingStreamResult<()> {
    let (mut origins, mut vectors, mut lengths) = (vec![], vec![], vec![]);
    for a in items {
        lengths.push(a.is_some() as usize);
        if let Some((o, v)) = a {
            origins.push(o);
            vectors.push(v);
        }
    }
    rec.send_columns(
        path,
        all.to_vec(),
        Arrows2D::from_vectors(vectors)
            .with_origins(origins)
            .columns(lengths)?,
    )
}

fn log_scene(
    rec: &RecordingStream,
    ctx: &Context,
    mem: &mut Memory,
    batch: &[StepRecord],
    all: &[TimeColumn],
) -> RecordingStreamResult<()> {
    let n = batch.len();
    let drawings: Vec<_> = batch.iter().map(|r| ctx.vehicle.draw(&r.state)).collect();

    let mut strips = Vec::with_capacity(n * N_STRIPS);
    let mut colors = Vec::with_capacity(n * N_STRIPS);
    for (r, d) in batch.iter().zip(&drawings) {
        for (seg, part) in &d.strips {
            strips.push(seg.to_vec());
            colors.push(part_color(*part, r.state.mode));
        }
    }
    rec.send_columns(
        paths::BODY,
        all.to_vec(),
        LineStrips2D::new(strips)
            .with_colors(colors)
            .columns(std::iter::repeat_n(N_STRIPS, n))?,
    )?;

    let labels = batch.iter().map(label);
    rec.send_columns(
        paths::COM,
        all.to_vec(),
        Points2D::new(drawings.iter().map(|d| d.com))
            .with_labels(labels)
            .with_colors(batch.iter().map(|r| mode_color(r.state.mode)))
            .columns(std::iter::repeat_n(1, n))?,
    )?;
    rec.send_columns(
        paths::FEET,
        all.to_vec(),
        Points2D::new(drawings.iter().flat_map(|d| d.feet)).columns(std::iter::repeat_n(2, n))?,
    )?;
    rec.send_columns(
        paths::BUMPER,
        all.to_vec(),
        Points2D::new(drawings.iter().map(|d| d.bumper)).columns(std::iter::repeat_n(1, n))?,
    )?;
    rec.send_columns(
        paths::CONTACTS,
        all.to_vec(),
        Points2D::new(drawings.iter().flat_map(|d| d.contacts.iter().copied())).columns(
            drawings
                .iter()
                .map(|d| d.contacts.len())
                .collect::<Vec<_>>(),
        )?,
    )?;
    arrows(rec, paths::THRUST, all, drawings.iter().map(|d| d.thrust))?;
    arrows(rec, paths::FLAP, all, drawings.iter().map(|d| d.flap))?;
    arrows(
        rec,
        paths::WALL_REACTION,
        all,
        drawings.iter().map(|d| d.wall),
    )?;
    arrows(
        rec,
        paths::GROUND_REACTION,
        all,
        drawings.iter().map(|d| d.ground),
    )?;

    // Trail: CoM sampled every TRAIL_SAMPLE_S, a row every TRAIL_ROW_S with the last TRAIL_LEN samples.
    let mut trail_rows: Vec<&StepRecord> = vec![];
    let mut trail_strips: Vec<Vec<P2>> = vec![];
    for (r, d) in batch.iter().zip(&drawings) {
        let t = r.state.t;
        if t >= mem.next_trail_sample || mem.trail.is_empty() {
            mem.trail.push_back(d.com);
            if mem.trail.len() > TRAIL_LEN {
                mem.trail.pop_front();
            }
            mem.next_trail_sample = t + TRAIL_SAMPLE_S;
        }
        if t >= mem.next_trail_row && mem.trail.len() >= 2 {
            trail_rows.push(r);
            trail_strips.push(mem.trail.iter().copied().collect());
            mem.next_trail_row = t + TRAIL_ROW_S;
        }
    }
    if !trail_rows.is_empty() {
        let n = trail_rows.len();
        rec.send_columns(
            paths::TRAIL,
            times(trail_rows.into_iter()),
            LineStrips2D::new(trail_strips).columns(std::iter::repeat_n(1, n))?,
        )?;
    }
    Ok(())
}

fn label(r: &StepRecord) -> String {
    let plant = mode_name(r.state.mode);
    match r.mode {
        Some(m) if m.est_mode != r.state.mode => {
            format!(
                "{plant} (est. {}) | {}",
                mode_name(m.est_mode),
                law_name(m.law)
            )
        }
        Some(m) => format!("{plant} | {}", law_name(m.law)),
        None => plant.to_string(),
    }
}

fn event_level(kind: EventKind) -> &'static str {
    match kind {
        EventKind::Overturn | EventKind::Singular => TextLogLevel::ERROR,
        EventKind::Abort | EventKind::Separation => TextLogLevel::WARN,
        _ => TextLogLevel::INFO,
    }
}

fn mode_level(mode: u32) -> &'static str {
    match PlantMode::from_u32(mode) {
        Some(PlantMode::Fault) | Some(PlantMode::SING) | None => TextLogLevel::ERROR,
        Some(PlantMode::SEP) => TextLogLevel::WARN,
        _ => TextLogLevel::INFO,
    }
}

const SUPERVISOR_FLAGS: [(u32, &str, &str); 7] = [
    (flags::ABORT, "abort", TextLogLevel::WARN),
    (flags::FAILSAFE, "failsafe", TextLogLevel::WARN),
    (flags::FAULT_LATCHED, "fault latched", TextLogLevel::ERROR),
    (flags::MISSION_DONE, "mission done", TextLogLevel::INFO),
    (flags::CONTACT_STEP, "contact step", TextLogLevel::DEBUG),
    (flags::SEPARATED, "separated", TextLogLevel::WARN),
    (flags::SINGULAR, "allocation singular", TextLogLevel::ERROR),
];

const PLANT_FLAGS: [(u32, &str, &str); 4] = [
    (
        state_flags::TERMINAL,
        "terminal state: the run ends",
        TextLogLevel::INFO,
    ),
    (
        state_flags::COMMAND_HELD,
        "command held (late command)",
        TextLogLevel::DEBUG,
    ),
    (
        state_flags::FAILSAFE,
        "plant failsafe law active",
        TextLogLevel::WARN,
    ),
    (
        state_flags::SUPERVISOR_LOST,
        "supervisor lost: plant safe default",
        TextLogLevel::WARN,
    ),
];

fn phase_name(ctx: &Context, phase: u32) -> String {
    match ctx.phase_names.get(phase as usize) {
        Some(n) => format!("{phase} `{n}`"),
        None => phase.to_string(),
    }
}

fn text(rec: &RecordingStream, path: &str, msg: String, level: &str) -> RecordingStreamResult<()> {
    rec.log(path, &TextLog::new(msg).with_level(level))
}

/// Text log entries for what changed between `prev` and `r` (or the initial state when `prev` is None).
fn log_events(
    rec: &RecordingStream,
    ctx: &Context,
    mem: &Memory,
    r: &StepRecord,
) -> RecordingStreamResult<()> {
    let s = &r.state;
    let k = r.seq();
    for e in s.events.iter().take(s.n_events as usize) {
        let Some(kind) = EventKind::from_u32(e.kind) else {
            continue;
        };
        set_time(rec, k, e.t);
        let msg = format!(
            "{} at t = {:.4} s (x = {:.3}, z = {:.3}, phi = {:.3})",
            kind.name(),
            e.t,
            e.pose[0],
            e.pose[1],
            e.pose[2]
        );
        text(rec, paths::EVENTS_PLANT, msg, event_level(kind))?;
    }
    set_time(rec, k, s.t);
    match mem.prev_state.map(|p| p.mode) {
        None => text(
            rec,
            paths::EVENTS_PLANT,
            format!("plant mode {} at start", mode_name(s.mode)),
            TextLogLevel::INFO,
        )?,
        Some(pm) if pm != s.mode => {
            let msg = format!("plant mode {} -> {}", mode_name(pm), mode_name(s.mode));
            text(rec, paths::EVENTS_PLANT, msg, mode_level(s.mode))?
        }
        _ => {}
    }
    let prev_flags = mem.prev_state.map_or(0, |p| p.flags);
    for (bit, what, level) in PLANT_FLAGS {
        if s.flags & bit != 0 && prev_flags & bit == 0 {
            text(rec, paths::EVENTS_PLANT, what.to_string(), level)?;
        }
    }
    let Some(m) = r.mode else { return Ok(()) };
    let pm = mem.prev_mode;
    match pm {
        None => text(
            rec,
            paths::EVENTS_SUPERVISOR,
            format!(
                "supervisor: estimate {}, law {}, phase {}",
                mode_name(m.est_mode),
                law_name(m.law),
                phase_name(ctx, m.phase)
            ),
            TextLogLevel::INFO,
        )?,
        Some(p) => {
            if p.est_mode != m.est_mode {
                let msg = format!(
                    "estimated mode {} -> {}",
                    mode_name(p.est_mode),
                    mode_name(m.est_mode)
                );
                text(rec, paths::EVENTS_SUPERVISOR, msg, mode_level(m.est_mode))?;
            }
            if p.law != m.law {
                let msg = format!("law {} -> {}", law_name(p.law), law_name(m.law));
                text(rec, paths::EVENTS_SUPERVISOR, msg, TextLogLevel::INFO)?;
            }
            if p.phase != m.phase {
                let msg = format!(
                    "phase {} -> {}",
                    phase_name(ctx, p.phase),
                    phase_name(ctx, m.phase)
                );
                text(rec, paths::EVENTS_SUPERVISOR, msg, TextLogLevel::INFO)?;
            }
        }
    }
    let prev_sflags = pm.map_or(0, |p| p.flags);
    for (bit, what, level) in SUPERVISOR_FLAGS {
        if m.flags & bit != 0 && prev_sflags & bit == 0 {
            text(rec, paths::EVENTS_SUPERVISOR, what.to_string(), level)?;
        }
    }
    Ok(())
}

fn log_deadline_misses(
    rec: &RecordingStream,
    mem: &mut Memory,
    batch: &[StepRecord],
) -> RecordingStreamResult<()> {
    let mut rows = vec![];
    for r in batch {
        let m = r.state.deadline_misses;
        if mem.misses.is_some_and(|prev| m > prev) || (mem.misses.is_none() && m > 0) {
            rows.push(r);
        }
        mem.misses = Some(m);
    }
    if rows.is_empty() {
        return Ok(());
    }
    let n = rows.len();
    let values: Vec<f64> = rows
        .iter()
        .map(|r| r.state.deadline_misses as f64)
        .collect();
    rec.send_columns(
        paths::DEADLINE_MISSES,
        times(rows.into_iter()),
        Scalars::new(values).columns(std::iter::repeat_n(1, n))?,
    )
}
