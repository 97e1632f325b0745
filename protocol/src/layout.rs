//! The wire layout of every message as data: for each `#[repr(C)]` struct its size, alignment,
//! iceoryx2 type name and fields (name, C scalar type, element count, offset and size, taken
//! from the compiler with `core::mem::offset_of!` and `size_of`), and the protocol's constants.
//! The C header (`include/dfav.h`) and the Python structures (`python/dfav/wire.py`) are
//! generated from these tables ([`crate::generate`]); [`StructLayout::check_covered`] proves that
//! a table lists every byte of its struct, so a field added in Rust and not here fails a test.

use crate::messages::*;
use crate::seat::{seat_timing, seat_verdict, SeatMsg, SEAT_MAGIC};
use crate::services::{topic, EVENT_SUFFIX, PROTOCOL_ATTRIBUTE};
use core::mem::{align_of, offset_of, size_of};
use model::signals::{flags as supervisor_flags, sat, MAX_EVENTS_PER_STEP};

/// The scalar type of a field (or of its elements), or a nested message struct.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    U32,
    U64,
    I64,
    F64,
    /// A nested struct, by its C name (`DfavHeader`).
    Struct(&'static str),
}

impl Scalar {
    /// The C spelling (`uint32_t`, `DfavHeader`).
    pub fn c_name(self) -> &'static str {
        match self {
            Scalar::U32 => "uint32_t",
            Scalar::U64 => "uint64_t",
            Scalar::I64 => "int64_t",
            Scalar::F64 => "double",
            Scalar::Struct(name) => name,
        }
    }
}

/// One field of a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldLayout {
    /// The Rust field name (also the C and Python one).
    pub name: &'static str,
    pub scalar: Scalar,
    /// Array length; 0 for a single value.
    pub count: usize,
    pub offset: usize,
    pub size: usize,
}

/// One `#[repr(C)]` message struct.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StructLayout {
    /// `StateMsg`.
    pub rust_name: &'static str,
    /// `DfavState` (the C typedef; the Python class drops the `Dfav`).
    pub c_name: &'static str,
    pub size: usize,
    pub align: usize,
    /// The name iceoryx2 matches a payload on (None: only ever nested in another message).
    pub type_name: Option<&'static str>,
    pub doc: &'static str,
    pub fields: Vec<FieldLayout>,
}

impl StructLayout {
    /// The fields follow each other without gaps and end at the struct's size: the table lists
    /// every byte (the messages have no implicit padding).
    pub fn check_covered(&self) -> Result<(), LayoutGap> {
        let mut end = 0;
        for f in &self.fields {
            if f.offset != end {
                return Err(LayoutGap::Field {
                    strukt: self.rust_name,
                    field: f.name,
                    offset: f.offset,
                    previous_end: end,
                });
            }
            end = f.offset + f.size;
        }
        if end != self.size {
            return Err(LayoutGap::End {
                strukt: self.rust_name,
                fields_end: end,
                size: self.size,
            });
        }
        Ok(())
    }
}

/// Bytes of a message that its layout table does not list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LayoutGap {
    /// A field does not start where the one before it ends.
    Field {
        strukt: &'static str,
        field: &'static str,
        offset: usize,
        previous_end: usize,
    },
    /// The listed fields end before the struct does.
    End {
        strukt: &'static str,
        fields_end: usize,
        size: usize,
    },
}

impl std::fmt::Display for LayoutGap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LayoutGap::Field { strukt, field, offset, previous_end } => write!(
                f,
                "{strukt}.{field} at offset {offset} but the previous field ends at {previous_end}"
            ),
            LayoutGap::End { strukt, fields_end, size } => write!(
                f,
                "{strukt}: the listed fields end at {fields_end}, the struct is {size} bytes (a field is missing from protocol/src/layout.rs)"
            ),
        }
    }
}

impl std::error::Error for LayoutGap {}

fn size_of_field<S, F>(_: fn(&S) -> &F) -> usize {
    size_of::<F>()
}

macro_rules! field {
    ($s:ty, $f:ident, $scalar:expr) => {
        field!($s, $f, $scalar, 0)
    };
    ($s:ty, $f:ident, $scalar:expr, $count:expr) => {
        FieldLayout {
            name: stringify!($f),
            scalar: $scalar,
            count: $count,
            offset: offset_of!($s, $f),
            size: size_of_field::<$s, _>(|s| &s.$f),
        }
    };
}

/// The iceoryx2 type names of the payloads (the `#[type_name]` attributes of messages.rs and
/// seat.rs; a unit test reads them there).
pub const STATE_TYPE_NAME: &str = "dfav::State/v5";
pub const MODE_TYPE_NAME: &str = "dfav::Mode/v1";
pub const COMMAND_TYPE_NAME: &str = "dfav::Command/v3";
pub const HEARTBEAT_TYPE_NAME: &str = "dfav::Heartbeat/v1";
pub const SEAT_TYPE_NAME: &str = "dfav::Seat";

/// Every message struct, nested ones before the structs that contain them.
pub fn structs() -> Vec<StructLayout> {
    use Scalar::*;
    let n_events = MAX_EVENTS_PER_STEP;
    vec![
        StructLayout {
            rust_name: "Header",
            c_name: "DfavHeader",
            size: size_of::<Header>(),
            align: align_of::<Header>(),
            type_name: None,
            doc: "Common header of every message: protocol version, step seq, CLOCK_MONOTONIC publish stamp (ns).",
            fields: vec![
                field!(Header, protocol, U32),
                field!(Header, _pad, U32),
                field!(Header, seq, U64),
                field!(Header, stamp_ns, U64),
            ],
        },
        StructLayout {
            rust_name: "EventMsg",
            c_name: "DfavEvent",
            size: size_of::<EventMsg>(),
            align: align_of::<EventMsg>(),
            type_name: None,
            doc: "An event located inside a plant step: kind (DFAV_EVENT_*), time (s), pose x, z, phi, xd, zd, phid at the event.",
            fields: vec![
                field!(EventMsg, kind, U32),
                field!(EventMsg, _pad, U32),
                field!(EventMsg, t, F64),
                field!(EventMsg, pose, F64, 6),
            ],
        },
        StructLayout {
            rust_name: "ArrivalMsg",
            c_name: "DfavArrival",
            size: size_of::<ArrivalMsg>(),
            align: align_of::<ArrivalMsg>(),
            type_name: None,
            doc: "A Command that took effect inside a plant step ([link]): time (s), its seq, its inputs u_m, u_f (saturated).",
            fields: vec![
                field!(ArrivalMsg, t, F64),
                field!(ArrivalMsg, seq, U64),
                field!(ArrivalMsg, u_m, F64),
                field!(ArrivalMsg, u_f, F64),
            ],
        },
        StructLayout {
            rust_name: "LinkCounters",
            c_name: "DfavLinkCounters",
            size: size_of::<LinkCounters>(),
            align: align_of::<LinkCounters>(),
            type_name: None,
            doc: "The command link's counters so far ([link]): sent, lost, overtaken, applied; the applied Commands' delays (ns; the squares of their jitter in ns^2).",
            fields: vec![
                field!(LinkCounters, sent, U64),
                field!(LinkCounters, lost, U64),
                field!(LinkCounters, overtaken, U64),
                field!(LinkCounters, applied, U64),
                field!(LinkCounters, delay_sum_ns, U64),
                field!(LinkCounters, delay_min_ns, U64),
                field!(LinkCounters, delay_max_ns, U64),
                field!(LinkCounters, jitter_sq_sum_ns2, F64),
            ],
        },
        StructLayout {
            rust_name: "StepTiming",
            c_name: "DfavStepTiming",
            size: size_of::<StepTiming>(),
            align: align_of::<StepTiming>(),
            type_name: None,
            doc: "Timing of the step that produced a State, in ns; -1 when not measured.",
            fields: vec![
                field!(StepTiming, hop_state_ns, I64),
                field!(StepTiming, supervisor_compute_ns, I64),
                field!(StepTiming, hop_mode_ns, I64),
                field!(StepTiming, controller_compute_ns, I64),
                field!(StepTiming, hop_command_ns, I64),
                field!(StepTiming, loop_ns, I64),
                field!(StepTiming, wake_jitter_ns, I64),
                field!(StepTiming, plant_compute_ns, I64),
            ],
        },
        StructLayout {
            rust_name: "StateMsg",
            c_name: "DfavState",
            size: size_of::<StateMsg>(),
            align: align_of::<StateMsg>(),
            type_name: Some(STATE_TYPE_NAME),
            doc: "State k, published by the plant at t_k (docs/protocol.md, \"State\").",
            fields: vec![
                field!(StateMsg, header, Struct("DfavHeader")),
                field!(StateMsg, t, F64),
                field!(StateMsg, mode, U32),
                field!(StateMsg, pivot, U32),
                field!(StateMsg, pose, F64, 6),
                field!(StateMsg, alpha, F64),
                field!(StateMsg, alphad, F64),
                field!(StateMsg, beta, F64),
                field!(StateMsg, betad, F64),
                field!(StateMsg, theta, F64),
                field!(StateMsg, thetad, F64),
                field!(StateMsg, u_m, F64),
                field!(StateMsg, u_m_cmd, F64),
                field!(StateMsg, u_f, F64),
                field!(StateMsg, f_x, F64),
                field!(StateMsg, f_z, F64),
                field!(StateMsg, n_wall, F64),
                field!(StateMsg, n_ground, F64),
                field!(StateMsg, flags, U32),
                field!(StateMsg, n_events, U32),
                field!(StateMsg, events, Struct("DfavEvent"), n_events),
                field!(StateMsg, applied_command_seq, U64),
                field!(StateMsg, timing, Struct("DfavStepTiming")),
                field!(StateMsg, deadline_misses, U64),
                field!(StateMsg, late_commands, U64),
                field!(StateMsg, rejected_commands, U64),
                field!(StateMsg, steps_out_of_order, U64),
                field!(StateMsg, order_redraws, U64),
                field!(StateMsg, dead_peer_waits, U64),
                field!(StateMsg, measured, F64, 6),
                field!(StateMsg, applied_arrival_ns, I64),
                field!(StateMsg, link, Struct("DfavLinkCounters")),
                field!(StateMsg, start_inputs, F64, 2),
                field!(StateMsg, n_arrivals, U32),
                field!(StateMsg, _pad, U32),
                field!(StateMsg, arrivals, Struct("DfavArrival"), MAX_ARRIVALS_PER_STEP),
                field!(StateMsg, start_forces, F64, 2),
            ],
        },
        StructLayout {
            rust_name: "ModeMsg",
            c_name: "DfavMode",
            size: size_of::<ModeMsg>(),
            align: align_of::<ModeMsg>(),
            type_name: Some(MODE_TYPE_NAME),
            doc: "Mode k, published by the supervisor after State k (docs/protocol.md, \"Mode\").",
            fields: vec![
                field!(ModeMsg, header, Struct("DfavHeader")),
                field!(ModeMsg, state_stamp_ns, U64),
                field!(ModeMsg, state_recv_ns, U64),
                field!(ModeMsg, est_mode, U32),
                field!(ModeMsg, law, U32),
                field!(ModeMsg, phase, U32),
                field!(ModeMsg, flags, U32),
                field!(ModeMsg, phase_t0, F64),
                field!(ModeMsg, reference, F64, 16),
            ],
        },
        StructLayout {
            rust_name: "CommandMsg",
            c_name: "DfavCommand",
            size: size_of::<CommandMsg>(),
            align: align_of::<CommandMsg>(),
            type_name: Some(COMMAND_TYPE_NAME),
            doc: "Command k, published by the controller after Mode k (docs/protocol.md, \"Command\").",
            fields: vec![
                field!(CommandMsg, header, Struct("DfavHeader")),
                field!(CommandMsg, state_stamp_ns, U64),
                field!(CommandMsg, state_recv_ns, U64),
                field!(CommandMsg, mode_stamp_ns, U64),
                field!(CommandMsg, mode_recv_ns, U64),
                field!(CommandMsg, u_m_cmd, F64),
                field!(CommandMsg, u_f, F64),
                field!(CommandMsg, law, U32),
                field!(CommandMsg, sat, U32),
                field!(CommandMsg, flags, U32),
                field!(CommandMsg, order_flags, U32),
                field!(CommandMsg, f1, F64),
                field!(CommandMsg, f2, F64),
                field!(CommandMsg, lambda_hat, F64),
                field!(CommandMsg, err, F64, 4),
                field!(CommandMsg, steps_out_of_order, U64),
                field!(CommandMsg, order_redraws, U64),
                field!(CommandMsg, mode, Struct("DfavMode")),
            ],
        },
        StructLayout {
            rust_name: "HeartbeatMsg",
            c_name: "DfavHeartbeat",
            size: size_of::<HeartbeatMsg>(),
            align: align_of::<HeartbeatMsg>(),
            type_name: Some(HEARTBEAT_TYPE_NAME),
            doc: "Liveness and progress of one process, on heartbeat/<role> (docs/protocol.md, \"Liveness\").",
            fields: vec![
                field!(HeartbeatMsg, header, Struct("DfavHeader")),
                field!(HeartbeatMsg, role, U32),
                field!(HeartbeatMsg, pid, U32),
                field!(HeartbeatMsg, life, U32),
                field!(HeartbeatMsg, _pad, U32),
                field!(HeartbeatMsg, step, U64),
            ],
        },
        StructLayout {
            rust_name: "SeatMsg",
            c_name: "DfavSeat",
            size: size_of::<SeatMsg>(),
            align: align_of::<SeatMsg>(),
            type_name: Some(SEAT_TYPE_NAME),
            doc: "A claim of a seat or the launcher's answer (docs/protocol.md, \"Joining a seat\"); frozen across versions.",
            fields: vec![
                field!(SeatMsg, magic, U32),
                field!(SeatMsg, protocol, U32),
                field!(SeatMsg, role, U32),
                field!(SeatMsg, pid, U32),
                field!(SeatMsg, verdict, U32),
                field!(SeatMsg, timing, U32),
                field!(SeatMsg, state_size, U32),
                field!(SeatMsg, mode_size, U32),
                field!(SeatMsg, command_size, U32),
                field!(SeatMsg, heartbeat_size, U32),
            ],
        },
    ]
}

/// A named integer constant of the protocol, in a group (`STATE_FLAG`, `TERMINAL`, 1).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IntConstant {
    pub group: &'static str,
    pub name: String,
    pub value: u64,
}

/// Every integer constant: version, array lengths, flags, modes, laws, events, roles, life.
pub fn int_constants() -> Vec<IntConstant> {
    let c = |group, name: &str, value: u64| IntConstant {
        group,
        name: name.to_ascii_uppercase(),
        value,
    };
    let mut v = vec![
        c("", "PROTOCOL_VERSION", PROTOCOL_VERSION.into()),
        c("", "MAX_EVENTS_PER_STEP", MAX_EVENTS_PER_STEP as u64),
        c("", "MAX_ARRIVALS_PER_STEP", MAX_ARRIVALS_PER_STEP as u64),
        c("", "SEAT_MAGIC", SEAT_MAGIC.into()),
    ];
    use state_flags as sf;
    for (n, b) in [
        ("TERMINAL", sf::TERMINAL),
        ("COMMAND_HELD", sf::COMMAND_HELD),
        ("FAILSAFE", sf::FAILSAFE),
        ("SUPERVISOR_LOST", sf::SUPERVISOR_LOST),
        ("CONTROLLER_LOST", sf::CONTROLLER_LOST),
        ("PEER_SILENT", sf::PEER_SILENT),
        ("INPUT_REJECTED", sf::INPUT_REJECTED),
        ("COMMAND_LOST", sf::COMMAND_LOST),
        ("RESAMPLE", sf::RESAMPLE),
    ] {
        v.push(c("STATE_FLAG", n, b.into()));
    }
    use chain_flags as cf;
    for (n, b) in [
        ("STATE_REJECTED", cf::STATE_REJECTED),
        ("MODE_REJECTED", cf::MODE_REJECTED),
        ("STATE_LOST", cf::STATE_LOST),
        ("MODE_LOST", cf::MODE_LOST),
        ("RESAMPLE", cf::RESAMPLE),
        ("REJECTED", cf::REJECTED),
    ] {
        v.push(c("CHAIN_FLAG", n, b.into()));
    }
    use supervisor_flags as mf;
    for (n, b) in [
        ("ABORT", mf::ABORT),
        ("FAILSAFE", mf::FAILSAFE),
        ("FAULT_LATCHED", mf::FAULT_LATCHED),
        ("MISSION_DONE", mf::MISSION_DONE),
        ("CONTACT_STEP", mf::CONTACT_STEP),
        ("SEPARATED", mf::SEPARATED),
        ("SINGULAR", mf::SINGULAR),
    ] {
        v.push(c("MODE_FLAG", n, b.into()));
    }
    for (n, b) in [
        ("U_M_LOW", sat::U_M_LOW),
        ("U_M_HIGH", sat::U_M_HIGH),
        ("U_F", sat::U_F),
        ("SINGULAR", sat::SINGULAR),
    ] {
        v.push(c("SAT", n, b.into()));
    }
    for m in model::signals::PlantMode::ALL {
        v.push(c("PLANT_MODE", m.name(), m as u64));
    }
    for l in model::signals::Law::ALL {
        v.push(c("LAW", l.name(), l as u64));
    }
    for e in model::signals::EventKind::ALL {
        v.push(c("EVENT", e.name(), e as u64));
    }
    for r in Role::ALL {
        v.push(c("ROLE", role_upper(r), r as u64));
    }
    for (n, b) in [
        ("STARTING", life::STARTING),
        ("READY", life::READY),
        ("RUNNING", life::RUNNING),
        ("DONE", life::DONE),
        ("FAILED", life::FAILED),
    ] {
        v.push(c("LIFE", n, b.into()));
    }
    for (n, b) in [
        ("CLAIM", seat_verdict::CLAIM),
        ("GRANTED", seat_verdict::GRANTED),
        ("REFUSED", seat_verdict::REFUSED),
    ] {
        v.push(c("SEAT", n, b.into()));
    }
    for (n, b) in [
        ("LOCKSTEP", seat_timing::LOCKSTEP),
        ("REALTIME", seat_timing::REALTIME),
    ] {
        v.push(c("TIMING", n, b.into()));
    }
    v
}

fn role_upper(r: Role) -> &'static str {
    match r {
        Role::Plant => "PLANT",
        Role::Supervisor => "SUPERVISOR",
        Role::Controller => "CONTROLLER",
        Role::Bridge => "VIEWER_BRIDGE",
        Role::Recorder => "RECORDER",
    }
}

/// Every string constant: service-name pieces, the attribute, the type names.
pub fn str_constants() -> Vec<(&'static str, &'static str)> {
    vec![
        ("SERVICE_PREFIX", "dfav/"),
        ("PROTOCOL_ATTRIBUTE", PROTOCOL_ATTRIBUTE),
        ("EVENT_SUFFIX", EVENT_SUFFIX),
        ("TOPIC_STATE", topic::STATE),
        ("TOPIC_MODE", topic::MODE),
        ("TOPIC_COMMAND", topic::COMMAND),
        ("TOPIC_LOG_STATE", topic::LOG_STATE),
        ("TOPIC_LOG_MODE", topic::LOG_MODE),
        ("TOPIC_LOG_COMMAND", topic::LOG_COMMAND),
        ("TOPIC_HEARTBEAT", topic::HEARTBEAT),
        ("TOPIC_SEAT", "seat"),
        ("TYPE_NAME_STATE", STATE_TYPE_NAME),
        ("TYPE_NAME_MODE", MODE_TYPE_NAME),
        ("TYPE_NAME_COMMAND", COMMAND_TYPE_NAME),
        ("TYPE_NAME_HEARTBEAT", HEARTBEAT_TYPE_NAME),
        ("TYPE_NAME_SEAT", SEAT_TYPE_NAME),
    ]
}

/// One line per struct and field, `Struct size align` then `Struct.field offset size`: the
/// format the layout tests compare Rust, C and Python in.
pub fn layout_lines() -> String {
    let mut out = String::new();
    for s in structs() {
        out.push_str(&format!("{} {} {}\n", s.c_name, s.size, s.align));
        for f in &s.fields {
            out.push_str(&format!(
                "{}.{} {} {}\n",
                s.c_name, f.name, f.offset, f.size
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_covers_its_struct() {
        for s in structs() {
            s.check_covered().unwrap();
        }
    }

    #[test]
    fn type_names_are_the_derive_attributes() {
        let sources = [include_str!("messages.rs"), include_str!("seat.rs")].concat();
        for s in structs() {
            if let Some(name) = s.type_name {
                let attr = format!("#[type_name(\"{name}\")]\npub struct {}", s.rust_name);
                assert!(sources.contains(&attr), "{attr} not in messages.rs/seat.rs");
            }
        }
    }
}
