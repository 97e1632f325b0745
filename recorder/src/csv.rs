//! trace.csv and timing.csv: each column's name beside the code that writes its cell ([`TRACE`],
//! [`TIMING`]), so that a file's header and its rows are one definition and cannot drift apart.
//! Cells are formatted straight into the row's buffer (no String per cell: 10 000 rows/s at
//! 10 kHz).

use crate::imperfect_record::ImperfectColumns;
use crate::row::Row;
use bus::{state_flags, ModeMsg, StateMsg, StepTiming};
use model::signals::{Law, PlantMode};
use std::io::{self, Write};

/// One column: its name in the header and how a row writes its cell (`F`: a function of the
/// file's row type).
pub struct Column<F> {
    pub name: &'static str,
    pub cell: F,
}

/// How a trace.csv or a timing.csv cell is written.
pub type TraceCell = for<'a> fn(&TraceRow<'a>, &mut Vec<u8>) -> io::Result<()>;
pub type TimingCell = for<'a> fn(&TimingRow<'a>, &mut Vec<u8>) -> io::Result<()>;

/// The header line of `columns` (without its newline).
fn header<F>(columns: &[Column<F>]) -> String {
    columns.iter().map(|c| c.name).collect::<Vec<_>>().join(",")
}

/// The cells of a row under `columns`, separated by commas (no newline): `write` writes one.
fn cells<F>(
    w: &mut Vec<u8>,
    columns: &[Column<F>],
    write: impl Fn(&F, &mut Vec<u8>) -> io::Result<()>,
) -> io::Result<()> {
    for (i, c) in columns.iter().enumerate() {
        if i > 0 {
            w.push(b',');
        }
        write(&c.cell, w)?;
    }
    Ok(())
}

/// Row k of trace.csv: State k with its Mode and Command, and State k+1 (`next`), which reports
/// what step k applied.
pub struct TraceRow<'a> {
    pub row: &'a Row,
    pub next: Option<&'a StateMsg>,
}

impl TraceRow<'_> {
    fn s(&self) -> &StateMsg {
        &self.row.state
    }
    fn mode(&self) -> Option<&ModeMsg> {
        self.row.mode.as_ref()
    }
    fn cmd<T>(&self, f: impl Fn(&bus::CommandMsg) -> T) -> Option<T> {
        self.row.command.as_ref().map(f)
    }
    /// What step k applied, from State k+1 (None: the last row).
    fn applied(&self) -> Option<&StateMsg> {
        self.next
    }
}

fn num(w: &mut Vec<u8>, v: impl std::fmt::Display) -> io::Result<()> {
    write!(w, "{v}")
}

/// The value, or an empty cell.
fn maybe(w: &mut Vec<u8>, v: Option<impl std::fmt::Display>) -> io::Result<()> {
    match v {
        Some(v) => write!(w, "{v}"),
        None => Ok(()),
    }
}

/// Mode k's reference sample `i`, empty without a Mode or where the law has none (NaN).
fn reference(r: &TraceRow, i: usize) -> Option<f64> {
    r.mode().map(|m| m.reference[i]).filter(|v| !v.is_nan())
}

fn mode_name(m: u32) -> &'static str {
    PlantMode::from_u32(m).map(|m| m.name()).unwrap_or("?")
}

/// trace.csv's columns ([`TRACE`]). Row k is State k (t_k) with Mode k and Command k as the recorder received
/// them (`u_M_cmd`, `u_F_cmd`, the controller's diagnostics; `u_M` and `u_F` are the State's,
/// the plant's thrust and flap over the step into t_k), then what the plant applied over step
/// k (from t_k to t_k+1, reported in State k+1): `applied_seq` (the Command the inputs came from;
/// empty under the failsafe), `applied_u_M`, `applied_u_F` (after hold, failsafe and saturation;
/// after a contact inside the step, the inputs of its last part) and `flags` (the State flags of
/// step k, names joined by `|`). The last row has no step after it: its applied cells are empty.
/// After a contact inside step k the applied inputs are those from the (last) contact on, and
/// `resample_inputs` lists each contact as `t:u_M:u_F`, the inputs in force before it, joined by
/// `;` (empty: no contact in the step). Together they are every input the plant integrated.
pub const TRACE: &[Column<TraceCell>] = &[
    Column {
        name: "t",
        cell: |r, w| num(w, r.s().t),
    },
    Column {
        name: "seq",
        cell: |r, w| num(w, r.s().header.seq),
    },
    Column {
        name: "mode",
        cell: |r, w| num(w, mode_name(r.s().mode)),
    },
    Column {
        name: "est_mode",
        cell: |r, w| maybe(w, r.mode().map(|m| mode_name(m.est_mode))),
    },
    Column {
        name: "law",
        cell: |r, w| {
            maybe(
                w,
                r.mode()
                    .map(|m| Law::from_u32(m.law).map(|l| l.name()).unwrap_or("?")),
            )
        },
    },
    Column {
        name: "phase",
        cell: |r, w| maybe(w, r.mode().map(|m| m.phase)),
    },
    Column {
        name: "x",
        cell: |r, w| num(w, r.s().pose[0]),
    },
    Column {
        name: "z",
        cell: |r, w| num(w, r.s().pose[1]),
    },
    Column {
        name: "phi",
        cell: |r, w| num(w, r.s().pose[2]),
    },
    Column {
        name: "xd",
        cell: |r, w| num(w, r.s().pose[3]),
    },
    Column {
        name: "zd",
        cell: |r, w| num(w, r.s().pose[4]),
    },
    Column {
        name: "phid",
        cell: |r, w| num(w, r.s().pose[5]),
    },
    Column {
        name: "alpha",
        cell: |r, w| num(w, r.s().alpha),
    },
    Column {
        name: "alphad",
        cell: |r, w| num(w, r.s().alphad),
    },
    Column {
        name: "beta",
        cell: |r, w| num(w, r.s().beta),
    },
    Column {
        name: "betad",
        cell: |r, w| num(w, r.s().betad),
    },
    Column {
        name: "theta",
        cell: |r, w| num(w, r.s().theta),
    },
    Column {
        name: "thetad",
        cell: |r, w| num(w, r.s().thetad),
    },
    Column {
        name: "u_M",
        cell: |r, w| num(w, r.s().u_m),
    },
    Column {
        name: "u_M_cmd",
        cell: |r, w| maybe(w, r.cmd(|c| c.u_m_cmd)),
    },
    Column {
        name: "u_F",
        cell: |r, w| num(w, r.s().u_f),
    },
    Column {
        name: "u_F_cmd",
        cell: |r, w| maybe(w, r.cmd(|c| c.u_f)),
    },
    Column {
        name: "F_X",
        cell: |r, w| num(w, r.s().f_x),
    },
    Column {
        name: "F_Z",
        cell: |r, w| num(w, r.s().f_z),
    },
    Column {
        name: "N",
        cell: |r, w| num(w, r.s().n_wall),
    },
    Column {
        name: "N_g",
        cell: |r, w| num(w, r.s().n_ground),
    },
    Column {
        name: "x_r",
        cell: |r, w| maybe(w, reference(r, 0)),
    },
    Column {
        name: "z_r",
        cell: |r, w| maybe(w, reference(r, 5)),
    },
    Column {
        name: "theta_r",
        cell: |r, w| maybe(w, reference(r, 10)),
    },
    Column {
        name: "beta_r",
        cell: |r, w| maybe(w, reference(r, 13)),
    },
    Column {
        name: "F1",
        cell: |r, w| maybe(w, r.cmd(|c| c.f1)),
    },
    Column {
        name: "F2",
        cell: |r, w| maybe(w, r.cmd(|c| c.f2)),
    },
    Column {
        name: "lambda_hat",
        cell: |r, w| maybe(w, r.cmd(|c| c.lambda_hat)),
    },
    Column {
        name: "e_x",
        cell: |r, w| maybe(w, r.cmd(|c| c.err[0])),
    },
    Column {
        name: "e_z",
        cell: |r, w| maybe(w, r.cmd(|c| c.err[1])),
    },
    Column {
        name: "e_theta",
        cell: |r, w| maybe(w, r.cmd(|c| c.err[2])),
    },
    Column {
        name: "e_beta",
        cell: |r, w| maybe(w, r.cmd(|c| c.err[3])),
    },
    Column {
        name: "sat",
        cell: |r, w| maybe(w, r.cmd(|c| c.sat)),
    },
    Column {
        name: "sup_flags",
        cell: |r, w| num(w, r.mode().map_or(0, |m| m.flags)),
    },
    Column {
        name: "applied_seq",
        // The Command the inputs came from; empty under the failsafe.
        cell: |r, w| {
            maybe(
                w,
                r.applied()
                    .filter(|n| n.flags & state_flags::FAILSAFE == 0)
                    .map(|n| n.applied_command_seq)
                    .filter(|&seq| seq != u64::MAX),
            )
        },
    },
    Column {
        name: "applied_u_M",
        cell: |r, w| maybe(w, r.applied().map(|n| n.u_m_cmd)),
    },
    Column {
        name: "applied_u_F",
        cell: |r, w| maybe(w, r.applied().map(|n| n.u_f)),
    },
    Column {
        name: "flags",
        cell: |r, w| maybe(w, r.applied().map(|n| applied_flag_names(n.flags))),
    },
    Column {
        name: "resample_inputs",
        cell: |r, w| {
            for (i, (t, u, f)) in r.row.resamples.iter().enumerate() {
                let sep = if i == 0 { "" } else { ";" };
                write!(w, "{sep}{t}:{u}:{f}")?;
            }
            Ok(())
        },
    },
];

/// trace.csv's header: [`TRACE`], then the imperfect loop's columns the run has.
pub fn trace_header(columns: &ImperfectColumns) -> String {
    format!("{}{}", header(TRACE), columns.header())
}

/// Row k of trace.csv, with its newline.
pub fn write_trace_row(
    w: &mut Vec<u8>,
    row: &Row,
    next: Option<&StateMsg>,
    columns: &ImperfectColumns,
) -> io::Result<()> {
    let s = &row.state;
    let r = TraceRow { row, next };
    cells(w, TRACE, |cell, w| cell(&r, w))?;
    columns.write_row(w, s, next)?;
    writeln!(w)
}

/// Row k of timing.csv: the wake-up of step k (State k) and Command k's chain timing, which the
/// plant reports in State k+1, so it is written when both are known.
pub struct TimingRow<'a> {
    pub state: &'a StateMsg,
    pub next: Option<&'a StateMsg>,
}

impl TimingRow<'_> {
    /// Command k's chain (not measured: the last row).
    fn chain(&self) -> StepTiming {
        self.next.map_or_else(StepTiming::default, |n| n.timing)
    }
    /// A flag of what the plant applied over step k, 0 or 1 (empty: the last row).
    fn applied(&self, w: &mut Vec<u8>, flag: u32) -> io::Result<()> {
        maybe(w, self.next.map(|n| u8::from(n.flags & flag != 0)))
    }
}

/// A duration in µs with ns resolution; empty when not measured (negative).
fn us(w: &mut Vec<u8>, ns: i64) -> io::Result<()> {
    if ns >= 0 {
        write!(w, "{:.3}", ns as f64 / 1e3)?;
    }
    Ok(())
}

/// timing.csv's columns ([`TIMING`]): one row per step k, µs (empty: not measured). `jitter` is the plant's wake-up for
/// step k minus its deadline; the hops, computes and loop are those of Command k; `held`, `lost`
/// and `failsafe` say what the plant applied over step k instead; `misses` counts so far.
pub const TIMING: &[Column<TimingCell>] = &[
    Column {
        name: "seq",
        cell: |r, w| num(w, r.state.header.seq),
    },
    Column {
        name: "t",
        cell: |r, w| num(w, r.state.t),
    },
    Column {
        name: "jitter_us",
        cell: |r, w| us(w, r.state.timing.wake_jitter_ns),
    },
    Column {
        name: "hop_state_us",
        cell: |r, w| us(w, r.chain().hop_state_ns),
    },
    Column {
        name: "supervisor_compute_us",
        cell: |r, w| us(w, r.chain().supervisor_compute_ns),
    },
    Column {
        name: "hop_mode_us",
        cell: |r, w| us(w, r.chain().hop_mode_ns),
    },
    Column {
        name: "controller_compute_us",
        cell: |r, w| us(w, r.chain().controller_compute_ns),
    },
    Column {
        name: "hop_command_us",
        cell: |r, w| us(w, r.chain().hop_command_ns),
    },
    Column {
        name: "loop_us",
        cell: |r, w| us(w, r.chain().loop_ns),
    },
    Column {
        name: "plant_compute_us",
        cell: |r, w| us(w, r.chain().plant_compute_ns),
    },
    Column {
        name: "held",
        cell: |r, w| r.applied(w, state_flags::COMMAND_HELD),
    },
    Column {
        name: "lost",
        cell: |r, w| r.applied(w, state_flags::COMMAND_LOST),
    },
    Column {
        name: "failsafe",
        cell: |r, w| r.applied(w, state_flags::FAILSAFE),
    },
    Column {
        name: "misses",
        cell: |r, w| maybe(w, r.next.map(|n| n.deadline_misses)),
    },
];

/// timing.csv's header.
pub fn timing_header() -> String {
    header(TIMING)
}

/// Row k of timing.csv, with its newline.
pub fn write_timing_row(w: &mut Vec<u8>, s: &StateMsg, next: Option<&StateMsg>) -> io::Result<()> {
    let r = TimingRow { state: s, next };
    cells(w, TIMING, |cell, w| cell(&r, w))?;
    writeln!(w)
}

/// The State flags that say what the plant applied over a step (not TERMINAL or RESAMPLE,
/// which are about the State itself), by name.
const APPLIED_FLAGS: [(u32, &str); 7] = [
    (bus::state_flags::FAILSAFE, "FAILSAFE"),
    (bus::state_flags::COMMAND_HELD, "COMMAND_HELD"),
    (bus::state_flags::COMMAND_LOST, "COMMAND_LOST"),
    (bus::state_flags::INPUT_REJECTED, "INPUT_REJECTED"),
    (bus::state_flags::PEER_SILENT, "PEER_SILENT"),
    (bus::state_flags::CONTROLLER_LOST, "CONTROLLER_LOST"),
    (bus::state_flags::SUPERVISOR_LOST, "SUPERVISOR_LOST"),
];

/// `flags` as names joined by `|` (empty: none).
pub fn applied_flag_names(flags: u32) -> String {
    APPLIED_FLAGS
        .iter()
        .filter(|(bit, _)| flags & bit != 0)
        .map(|(_, name)| *name)
        .collect::<Vec<_>>()
        .join("|")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_messages::{command, mode, state};
    use std::collections::BTreeMap;

    #[test]
    fn applied_flags_are_named_and_the_states_own_are_left_out() {
        use bus::state_flags as sf;
        assert_eq!(applied_flag_names(0), "");
        assert_eq!(
            applied_flag_names(sf::FAILSAFE | sf::CONTROLLER_LOST | sf::TERMINAL),
            "FAILSAFE|CONTROLLER_LOST"
        );
        assert_eq!(
            applied_flag_names(sf::COMMAND_LOST | sf::INPUT_REJECTED | sf::RESAMPLE),
            "COMMAND_LOST|INPUT_REJECTED"
        );
    }

    /// The applied cells of a row whose next State is `next`.
    fn applied(next: Option<&StateMsg>) -> String {
        let row = Row {
            state: state(0, 0.0),
            mode: None,
            command: None,
            resamples: vec![],
        };
        let mut line = vec![];
        write_trace_row(&mut line, &row, next, &ImperfectColumns::default()).unwrap();
        let c = by_name(&trace_header(&ImperfectColumns::default()), &line);
        ["applied_seq", "applied_u_M", "applied_u_F", "flags"]
            .map(|n| c[n].clone())
            .join(",")
    }

    #[test]
    fn a_row_says_what_the_next_state_reports_applied() {
        let mut next = StateMsg {
            applied_command_seq: 41,
            u_m_cmd: 7.25,
            u_f: -0.1,
            ..Default::default()
        };
        assert_eq!(applied(Some(&next)), "41,7.25,-0.1,");
        next.flags = bus::state_flags::FAILSAFE | bus::state_flags::PEER_SILENT;
        assert_eq!(applied(Some(&next)), ",7.25,-0.1,FAILSAFE|PEER_SILENT");
        assert_eq!(applied(None), ",,,");
    }

    /// The cells of one trace row, by the header's column names.
    fn by_name(header: &str, line: &[u8]) -> BTreeMap<String, String> {
        let line = String::from_utf8(line.to_vec()).unwrap();
        let line = line.strip_suffix('\n').expect("a row ends its line");
        let names: Vec<&str> = header.split(',').collect();
        let values: Vec<&str> = line.split(',').collect();
        assert_eq!(names.len(), values.len(), "{line}");
        names
            .into_iter()
            .zip(values)
            .map(|(n, v)| (n.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn a_full_row_puts_each_value_under_its_column() {
        let row = Row {
            state: state(4, 0.004),
            mode: Some(mode(4)),
            command: Some(command(4)),
            resamples: vec![(0.0042, 7.0, 0.01), (0.0045, 7.25, 0.02)],
        };
        let mut next = state(5, 0.005);
        next.applied_command_seq = 4;
        next.u_m_cmd = 7.75;
        next.u_f = 0.015;
        next.flags = bus::state_flags::COMMAND_HELD | bus::state_flags::TERMINAL;
        let mut line = vec![];
        write_trace_row(&mut line, &row, Some(&next), &ImperfectColumns::default()).unwrap();
        let c = by_name(&trace_header(&ImperfectColumns::default()), &line);
        let want = [
            ("t", "0.004"),
            ("seq", "4"),
            ("mode", PlantMode::ALL[0].name()),
            ("est_mode", PlantMode::ALL[1].name()),
            ("law", Law::ALL[2].name()),
            ("phase", "3"),
            ("x", "1"),
            ("z", "2"),
            ("phi", "0.5"),
            ("xd", "-0.25"),
            ("zd", "0.125"),
            ("phid", "3"),
            ("alpha", "0.1"),
            ("alphad", "0.2"),
            ("beta", "0.3"),
            ("betad", "0.4"),
            ("theta", "0.5"),
            ("thetad", "0.6"),
            ("u_M", "7.5"),
            ("u_M_cmd", "8"),
            ("u_F", "-0.05"),
            ("u_F_cmd", "0.02"),
            ("F_X", "11"),
            ("F_Z", "12"),
            ("N", "13"),
            ("N_g", "14"),
            ("x_r", "0.75"),
            ("z_r", "1.25"),
            ("theta_r", "-0.5"),
            ("beta_r", "0.0625"),
            ("F1", "-1.5"),
            ("F2", "2.5"),
            ("lambda_hat", "0.9"),
            ("e_x", "0.01"),
            ("e_z", "0.02"),
            ("e_theta", "0.03"),
            ("e_beta", "0.04"),
            ("sat", "1"),
            ("sup_flags", "5"),
            ("applied_seq", "4"),
            ("applied_u_M", "7.75"),
            ("applied_u_F", "0.015"),
            ("flags", "COMMAND_HELD"),
            ("resample_inputs", "0.0042:7:0.01;0.0045:7.25:0.02"),
        ];
        assert_eq!(c.len(), want.len());
        for (name, value) in want {
            assert_eq!(c[name], value, "{name}");
        }
    }

    #[test]
    fn a_row_without_its_mode_command_or_next_state_leaves_their_cells_empty() {
        let row = Row {
            state: state(9, 0.009),
            mode: None,
            command: None,
            resamples: vec![],
        };
        let mut line = vec![];
        write_trace_row(&mut line, &row, None, &ImperfectColumns::default()).unwrap();
        let c = by_name(&trace_header(&ImperfectColumns::default()), &line);
        for name in [
            "est_mode",
            "law",
            "phase",
            "u_M_cmd",
            "u_F_cmd",
            "x_r",
            "z_r",
            "theta_r",
            "beta_r",
            "F1",
            "F2",
            "lambda_hat",
            "e_x",
            "e_z",
            "e_theta",
            "e_beta",
            "sat",
            "applied_seq",
            "applied_u_M",
            "applied_u_F",
            "flags",
            "resample_inputs",
        ] {
            assert_eq!(c[name], "", "{name}");
        }
        assert_eq!(c["u_M"], "7.5");
        assert_eq!(c["u_F"], "-0.05");
        assert_eq!(c["sup_flags"], "0");
        assert_eq!(c["seq"], "9");
    }

    #[test]
    fn the_imperfect_columns_follow_the_header_and_the_row() {
        let columns = ImperfectColumns {
            link: true,
            measured: vec![0, 2],
            delay_steps: 0,
        };
        let header = trace_header(&columns);
        let mut s = state(2, 0.002);
        s.measured = [1.5, 0.0, 0.25, 0.0, 0.0, 0.0];
        let row = Row {
            state: s,
            mode: None,
            command: None,
            resamples: vec![],
        };
        let mut line = vec![];
        write_trace_row(&mut line, &row, None, &columns).unwrap();
        let c = by_name(&header, &line);
        assert_eq!(c["meas_x"], "1.5");
        assert_eq!(c["meas_phi"], "0.25");
        assert_eq!(c["arrivals"], "");
    }

    #[test]
    fn a_timing_row_holds_the_wake_up_of_its_step_and_the_chain_of_the_next() {
        let mut s = state(3, 0.003);
        s.timing.wake_jitter_ns = 1500;
        let mut next = state(4, 0.004);
        next.timing.hop_state_ns = 2000;
        next.timing.supervisor_compute_ns = 2500;
        next.timing.hop_mode_ns = -1;
        next.timing.controller_compute_ns = 1;
        next.timing.hop_command_ns = 10_000;
        next.timing.loop_ns = 123_456;
        next.timing.plant_compute_ns = 0;
        next.flags = bus::state_flags::COMMAND_LOST | bus::state_flags::FAILSAFE;
        next.deadline_misses = 2;
        let mut w = vec![];
        write_timing_row(&mut w, &s, Some(&next)).unwrap();
        let c = by_name(&timing_header(), &w);
        let want = [
            ("seq", "3"),
            ("t", "0.003"),
            ("jitter_us", "1.500"),
            ("hop_state_us", "2.000"),
            ("supervisor_compute_us", "2.500"),
            ("hop_mode_us", ""),
            ("controller_compute_us", "0.001"),
            ("hop_command_us", "10.000"),
            ("loop_us", "123.456"),
            ("plant_compute_us", "0.000"),
            ("held", "0"),
            ("lost", "1"),
            ("failsafe", "1"),
            ("misses", "2"),
        ];
        assert_eq!(c.len(), want.len());
        for (name, value) in want {
            assert_eq!(c[name], value, "{name}");
        }
        // The last row: nothing after it measured the chain.
        let mut w = vec![];
        write_timing_row(&mut w, &s, None).unwrap();
        let c = by_name(&timing_header(), &w);
        assert_eq!(c["jitter_us"], "1.500");
        for name in [
            "hop_state_us",
            "loop_us",
            "held",
            "lost",
            "failsafe",
            "misses",
        ] {
            assert_eq!(c[name], "", "{name}");
        }
    }
}
