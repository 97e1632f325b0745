/* dfav wire protocol v6: the payloads dfav's processes exchange over iceoryx2 shared memory.
 * Generated from the Rust types (protocol/src/layout.rs) by `cargo run -p protocol --bin dfav-header -- --write`: do not edit.
 * docs/protocol.md says what each field means (unit, frame, sign) and the step handshake. */
#ifndef DFAV_H
#define DFAV_H

#include <stddef.h>
#include <stdint.h>

#if defined(__cplusplus)
#define DFAV_STATIC_ASSERT(cond, msg) static_assert(cond, msg)
#else
#define DFAV_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#endif


#define DFAV_PROTOCOL_VERSION 6u
#define DFAV_MAX_EVENTS_PER_STEP 4u
#define DFAV_MAX_ARRIVALS_PER_STEP 8u
#define DFAV_SEAT_MAGIC 1447118404u

#define DFAV_STATE_FLAG_TERMINAL 1u
#define DFAV_STATE_FLAG_COMMAND_HELD 2u
#define DFAV_STATE_FLAG_FAILSAFE 4u
#define DFAV_STATE_FLAG_SUPERVISOR_LOST 8u
#define DFAV_STATE_FLAG_CONTROLLER_LOST 16u
#define DFAV_STATE_FLAG_PEER_SILENT 32u
#define DFAV_STATE_FLAG_INPUT_REJECTED 64u
#define DFAV_STATE_FLAG_COMMAND_LOST 128u
#define DFAV_STATE_FLAG_RESAMPLE 256u

#define DFAV_CHAIN_FLAG_STATE_REJECTED 65536u
#define DFAV_CHAIN_FLAG_MODE_REJECTED 131072u
#define DFAV_CHAIN_FLAG_STATE_LOST 262144u
#define DFAV_CHAIN_FLAG_MODE_LOST 524288u
#define DFAV_CHAIN_FLAG_RESAMPLE 1048576u
#define DFAV_CHAIN_FLAG_REJECTED 196608u

#define DFAV_MODE_FLAG_ABORT 1u
#define DFAV_MODE_FLAG_FAILSAFE 2u
#define DFAV_MODE_FLAG_FAULT_LATCHED 4u
#define DFAV_MODE_FLAG_MISSION_DONE 8u
#define DFAV_MODE_FLAG_CONTACT_STEP 16u
#define DFAV_MODE_FLAG_SEPARATED 32u
#define DFAV_MODE_FLAG_SINGULAR 64u

#define DFAV_SAT_U_M_LOW 1u
#define DFAV_SAT_U_M_HIGH 2u
#define DFAV_SAT_U_F 4u
#define DFAV_SAT_SINGULAR 8u

#define DFAV_PLANT_MODE_L 0u
#define DFAV_PLANT_MODE_TOL 1u
#define DFAV_PLANT_MODE_FF 2u
#define DFAV_PLANT_MODE_SS 3u
#define DFAV_PLANT_MODE_FAULT 4u
#define DFAV_PLANT_MODE_SEP 5u
#define DFAV_PLANT_MODE_SING 6u

#define DFAV_LAW_OFF 0u
#define DFAV_LAW_NAIVE_RAMP 1u
#define DFAV_LAW_THRUST_STEP 2u
#define DFAV_LAW_HYBRID_TAKEOFF 3u
#define DFAV_LAW_FREE_FLIGHT 4u
#define DFAV_LAW_WALL 5u
#define DFAV_LAW_ADAPTIVE 6u
#define DFAV_LAW_LAND 7u
#define DFAV_LAW_FAILSAFE 8u

#define DFAV_EVENT_TURN 0u
#define DFAV_EVENT_ABORT 1u
#define DFAV_EVENT_LIFTOFF 2u
#define DFAV_EVENT_TOUCHDOWN 3u
#define DFAV_EVENT_IMPACT 4u
#define DFAV_EVENT_SEPARATION 5u
#define DFAV_EVENT_OVERTURN 6u
#define DFAV_EVENT_LANDED 7u
#define DFAV_EVENT_SINGULAR 8u

#define DFAV_ROLE_PLANT 0u
#define DFAV_ROLE_SUPERVISOR 1u
#define DFAV_ROLE_CONTROLLER 2u
#define DFAV_ROLE_VIEWER_BRIDGE 3u
#define DFAV_ROLE_RECORDER 4u

#define DFAV_LIFE_STARTING 0u
#define DFAV_LIFE_READY 1u
#define DFAV_LIFE_RUNNING 2u
#define DFAV_LIFE_DONE 3u
#define DFAV_LIFE_FAILED 4u

#define DFAV_SEAT_CLAIM 0u
#define DFAV_SEAT_GRANTED 1u
#define DFAV_SEAT_REFUSED 2u

#define DFAV_TIMING_LOCKSTEP 0u
#define DFAV_TIMING_REALTIME 1u

/* Service names are DFAV_SERVICE_PREFIX <run-id> "/" <topic>; each has an event service <name> DFAV_EVENT_SUFFIX. */
#define DFAV_SERVICE_PREFIX "dfav/"
#define DFAV_PROTOCOL_ATTRIBUTE "dfav.protocol"
#define DFAV_EVENT_SUFFIX "/ev"
#define DFAV_TOPIC_STATE "state"
#define DFAV_TOPIC_MODE "mode"
#define DFAV_TOPIC_COMMAND "command"
#define DFAV_TOPIC_LOG_STATE "log/state"
#define DFAV_TOPIC_LOG_MODE "log/mode"
#define DFAV_TOPIC_LOG_COMMAND "log/command"
#define DFAV_TOPIC_HEARTBEAT "heartbeat"
#define DFAV_TOPIC_SEAT "seat"
#define DFAV_TYPE_NAME_STATE "dfav::State/v5"
#define DFAV_TYPE_NAME_MODE "dfav::Mode/v1"
#define DFAV_TYPE_NAME_COMMAND "dfav::Command/v3"
#define DFAV_TYPE_NAME_HEARTBEAT "dfav::Heartbeat/v1"
#define DFAV_TYPE_NAME_SEAT "dfav::Seat"

/* Common header of every message: protocol version, step seq, CLOCK_MONOTONIC publish stamp (ns). */
typedef struct DfavHeader {
    uint32_t protocol; /* offset 0, 4 bytes */
    uint32_t _pad; /* offset 4, 4 bytes */
    uint64_t seq; /* offset 8, 8 bytes */
    uint64_t stamp_ns; /* offset 16, 8 bytes */
} DfavHeader;
DFAV_STATIC_ASSERT(sizeof(DfavHeader) == 24, "DfavHeader: 24 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavHeader, protocol) == 0, "DfavHeader.protocol at 0");
DFAV_STATIC_ASSERT(offsetof(DfavHeader, _pad) == 4, "DfavHeader._pad at 4");
DFAV_STATIC_ASSERT(offsetof(DfavHeader, seq) == 8, "DfavHeader.seq at 8");
DFAV_STATIC_ASSERT(offsetof(DfavHeader, stamp_ns) == 16, "DfavHeader.stamp_ns at 16");

/* An event located inside a plant step: kind (DFAV_EVENT_*), time (s), pose x, z, phi, xd, zd, phid at the event. */
typedef struct DfavEvent {
    uint32_t kind; /* offset 0, 4 bytes */
    uint32_t _pad; /* offset 4, 4 bytes */
    double t; /* offset 8, 8 bytes */
    double pose[6]; /* offset 16, 48 bytes */
} DfavEvent;
DFAV_STATIC_ASSERT(sizeof(DfavEvent) == 64, "DfavEvent: 64 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavEvent, kind) == 0, "DfavEvent.kind at 0");
DFAV_STATIC_ASSERT(offsetof(DfavEvent, _pad) == 4, "DfavEvent._pad at 4");
DFAV_STATIC_ASSERT(offsetof(DfavEvent, t) == 8, "DfavEvent.t at 8");
DFAV_STATIC_ASSERT(offsetof(DfavEvent, pose) == 16, "DfavEvent.pose at 16");

/* A Command that took effect inside a plant step ([link]): time (s), its seq, its inputs u_m, u_f (saturated). */
typedef struct DfavArrival {
    double t; /* offset 0, 8 bytes */
    uint64_t seq; /* offset 8, 8 bytes */
    double u_m; /* offset 16, 8 bytes */
    double u_f; /* offset 24, 8 bytes */
} DfavArrival;
DFAV_STATIC_ASSERT(sizeof(DfavArrival) == 32, "DfavArrival: 32 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavArrival, t) == 0, "DfavArrival.t at 0");
DFAV_STATIC_ASSERT(offsetof(DfavArrival, seq) == 8, "DfavArrival.seq at 8");
DFAV_STATIC_ASSERT(offsetof(DfavArrival, u_m) == 16, "DfavArrival.u_m at 16");
DFAV_STATIC_ASSERT(offsetof(DfavArrival, u_f) == 24, "DfavArrival.u_f at 24");

/* The command link's counters so far ([link]): sent, lost, overtaken, applied; the applied Commands' delays (ns; the squares of their jitter in ns^2). */
typedef struct DfavLinkCounters {
    uint64_t sent; /* offset 0, 8 bytes */
    uint64_t lost; /* offset 8, 8 bytes */
    uint64_t overtaken; /* offset 16, 8 bytes */
    uint64_t applied; /* offset 24, 8 bytes */
    uint64_t delay_sum_ns; /* offset 32, 8 bytes */
    uint64_t delay_min_ns; /* offset 40, 8 bytes */
    uint64_t delay_max_ns; /* offset 48, 8 bytes */
    double jitter_sq_sum_ns2; /* offset 56, 8 bytes */
} DfavLinkCounters;
DFAV_STATIC_ASSERT(sizeof(DfavLinkCounters) == 64, "DfavLinkCounters: 64 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavLinkCounters, sent) == 0, "DfavLinkCounters.sent at 0");
DFAV_STATIC_ASSERT(offsetof(DfavLinkCounters, lost) == 8, "DfavLinkCounters.lost at 8");
DFAV_STATIC_ASSERT(offsetof(DfavLinkCounters, overtaken) == 16, "DfavLinkCounters.overtaken at 16");
DFAV_STATIC_ASSERT(offsetof(DfavLinkCounters, applied) == 24, "DfavLinkCounters.applied at 24");
DFAV_STATIC_ASSERT(offsetof(DfavLinkCounters, delay_sum_ns) == 32, "DfavLinkCounters.delay_sum_ns at 32");
DFAV_STATIC_ASSERT(offsetof(DfavLinkCounters, delay_min_ns) == 40, "DfavLinkCounters.delay_min_ns at 40");
DFAV_STATIC_ASSERT(offsetof(DfavLinkCounters, delay_max_ns) == 48, "DfavLinkCounters.delay_max_ns at 48");
DFAV_STATIC_ASSERT(offsetof(DfavLinkCounters, jitter_sq_sum_ns2) == 56, "DfavLinkCounters.jitter_sq_sum_ns2 at 56");

/* Timing of the step that produced a State, in ns; -1 when not measured. */
typedef struct DfavStepTiming {
    int64_t hop_state_ns; /* offset 0, 8 bytes */
    int64_t supervisor_compute_ns; /* offset 8, 8 bytes */
    int64_t hop_mode_ns; /* offset 16, 8 bytes */
    int64_t controller_compute_ns; /* offset 24, 8 bytes */
    int64_t hop_command_ns; /* offset 32, 8 bytes */
    int64_t loop_ns; /* offset 40, 8 bytes */
    int64_t wake_jitter_ns; /* offset 48, 8 bytes */
    int64_t plant_compute_ns; /* offset 56, 8 bytes */
} DfavStepTiming;
DFAV_STATIC_ASSERT(sizeof(DfavStepTiming) == 64, "DfavStepTiming: 64 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavStepTiming, hop_state_ns) == 0, "DfavStepTiming.hop_state_ns at 0");
DFAV_STATIC_ASSERT(offsetof(DfavStepTiming, supervisor_compute_ns) == 8, "DfavStepTiming.supervisor_compute_ns at 8");
DFAV_STATIC_ASSERT(offsetof(DfavStepTiming, hop_mode_ns) == 16, "DfavStepTiming.hop_mode_ns at 16");
DFAV_STATIC_ASSERT(offsetof(DfavStepTiming, controller_compute_ns) == 24, "DfavStepTiming.controller_compute_ns at 24");
DFAV_STATIC_ASSERT(offsetof(DfavStepTiming, hop_command_ns) == 32, "DfavStepTiming.hop_command_ns at 32");
DFAV_STATIC_ASSERT(offsetof(DfavStepTiming, loop_ns) == 40, "DfavStepTiming.loop_ns at 40");
DFAV_STATIC_ASSERT(offsetof(DfavStepTiming, wake_jitter_ns) == 48, "DfavStepTiming.wake_jitter_ns at 48");
DFAV_STATIC_ASSERT(offsetof(DfavStepTiming, plant_compute_ns) == 56, "DfavStepTiming.plant_compute_ns at 56");

/* State k, published by the plant at t_k (docs/protocol.md, "State"). */
#define DFAV_STATE_TYPE_NAME "dfav::State/v5"
typedef struct DfavState {
    DfavHeader header; /* offset 0, 24 bytes */
    double t; /* offset 24, 8 bytes */
    uint32_t mode; /* offset 32, 4 bytes */
    uint32_t pivot; /* offset 36, 4 bytes */
    double pose[6]; /* offset 40, 48 bytes */
    double alpha; /* offset 88, 8 bytes */
    double alphad; /* offset 96, 8 bytes */
    double beta; /* offset 104, 8 bytes */
    double betad; /* offset 112, 8 bytes */
    double theta; /* offset 120, 8 bytes */
    double thetad; /* offset 128, 8 bytes */
    double u_m; /* offset 136, 8 bytes */
    double u_m_cmd; /* offset 144, 8 bytes */
    double u_f; /* offset 152, 8 bytes */
    double f_x; /* offset 160, 8 bytes */
    double f_z; /* offset 168, 8 bytes */
    double n_wall; /* offset 176, 8 bytes */
    double n_ground; /* offset 184, 8 bytes */
    uint32_t flags; /* offset 192, 4 bytes */
    uint32_t n_events; /* offset 196, 4 bytes */
    DfavEvent events[4]; /* offset 200, 256 bytes */
    uint64_t applied_command_seq; /* offset 456, 8 bytes */
    DfavStepTiming timing; /* offset 464, 64 bytes */
    uint64_t deadline_misses; /* offset 528, 8 bytes */
    uint64_t late_commands; /* offset 536, 8 bytes */
    uint64_t rejected_commands; /* offset 544, 8 bytes */
    uint64_t steps_out_of_order; /* offset 552, 8 bytes */
    uint64_t order_redraws; /* offset 560, 8 bytes */
    uint64_t dead_peer_waits; /* offset 568, 8 bytes */
    double measured[6]; /* offset 576, 48 bytes */
    int64_t applied_arrival_ns; /* offset 624, 8 bytes */
    DfavLinkCounters link; /* offset 632, 64 bytes */
    double start_inputs[2]; /* offset 696, 16 bytes */
    uint32_t n_arrivals; /* offset 712, 4 bytes */
    uint32_t _pad; /* offset 716, 4 bytes */
    DfavArrival arrivals[8]; /* offset 720, 256 bytes */
    double start_forces[2]; /* offset 976, 16 bytes */
} DfavState;
DFAV_STATIC_ASSERT(sizeof(DfavState) == 992, "DfavState: 992 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavState, header) == 0, "DfavState.header at 0");
DFAV_STATIC_ASSERT(offsetof(DfavState, t) == 24, "DfavState.t at 24");
DFAV_STATIC_ASSERT(offsetof(DfavState, mode) == 32, "DfavState.mode at 32");
DFAV_STATIC_ASSERT(offsetof(DfavState, pivot) == 36, "DfavState.pivot at 36");
DFAV_STATIC_ASSERT(offsetof(DfavState, pose) == 40, "DfavState.pose at 40");
DFAV_STATIC_ASSERT(offsetof(DfavState, alpha) == 88, "DfavState.alpha at 88");
DFAV_STATIC_ASSERT(offsetof(DfavState, alphad) == 96, "DfavState.alphad at 96");
DFAV_STATIC_ASSERT(offsetof(DfavState, beta) == 104, "DfavState.beta at 104");
DFAV_STATIC_ASSERT(offsetof(DfavState, betad) == 112, "DfavState.betad at 112");
DFAV_STATIC_ASSERT(offsetof(DfavState, theta) == 120, "DfavState.theta at 120");
DFAV_STATIC_ASSERT(offsetof(DfavState, thetad) == 128, "DfavState.thetad at 128");
DFAV_STATIC_ASSERT(offsetof(DfavState, u_m) == 136, "DfavState.u_m at 136");
DFAV_STATIC_ASSERT(offsetof(DfavState, u_m_cmd) == 144, "DfavState.u_m_cmd at 144");
DFAV_STATIC_ASSERT(offsetof(DfavState, u_f) == 152, "DfavState.u_f at 152");
DFAV_STATIC_ASSERT(offsetof(DfavState, f_x) == 160, "DfavState.f_x at 160");
DFAV_STATIC_ASSERT(offsetof(DfavState, f_z) == 168, "DfavState.f_z at 168");
DFAV_STATIC_ASSERT(offsetof(DfavState, n_wall) == 176, "DfavState.n_wall at 176");
DFAV_STATIC_ASSERT(offsetof(DfavState, n_ground) == 184, "DfavState.n_ground at 184");
DFAV_STATIC_ASSERT(offsetof(DfavState, flags) == 192, "DfavState.flags at 192");
DFAV_STATIC_ASSERT(offsetof(DfavState, n_events) == 196, "DfavState.n_events at 196");
DFAV_STATIC_ASSERT(offsetof(DfavState, events) == 200, "DfavState.events at 200");
DFAV_STATIC_ASSERT(offsetof(DfavState, applied_command_seq) == 456, "DfavState.applied_command_seq at 456");
DFAV_STATIC_ASSERT(offsetof(DfavState, timing) == 464, "DfavState.timing at 464");
DFAV_STATIC_ASSERT(offsetof(DfavState, deadline_misses) == 528, "DfavState.deadline_misses at 528");
DFAV_STATIC_ASSERT(offsetof(DfavState, late_commands) == 536, "DfavState.late_commands at 536");
DFAV_STATIC_ASSERT(offsetof(DfavState, rejected_commands) == 544, "DfavState.rejected_commands at 544");
DFAV_STATIC_ASSERT(offsetof(DfavState, steps_out_of_order) == 552, "DfavState.steps_out_of_order at 552");
DFAV_STATIC_ASSERT(offsetof(DfavState, order_redraws) == 560, "DfavState.order_redraws at 560");
DFAV_STATIC_ASSERT(offsetof(DfavState, dead_peer_waits) == 568, "DfavState.dead_peer_waits at 568");
DFAV_STATIC_ASSERT(offsetof(DfavState, measured) == 576, "DfavState.measured at 576");
DFAV_STATIC_ASSERT(offsetof(DfavState, applied_arrival_ns) == 624, "DfavState.applied_arrival_ns at 624");
DFAV_STATIC_ASSERT(offsetof(DfavState, link) == 632, "DfavState.link at 632");
DFAV_STATIC_ASSERT(offsetof(DfavState, start_inputs) == 696, "DfavState.start_inputs at 696");
DFAV_STATIC_ASSERT(offsetof(DfavState, n_arrivals) == 712, "DfavState.n_arrivals at 712");
DFAV_STATIC_ASSERT(offsetof(DfavState, _pad) == 716, "DfavState._pad at 716");
DFAV_STATIC_ASSERT(offsetof(DfavState, arrivals) == 720, "DfavState.arrivals at 720");
DFAV_STATIC_ASSERT(offsetof(DfavState, start_forces) == 976, "DfavState.start_forces at 976");

/* Mode k, published by the supervisor after State k (docs/protocol.md, "Mode"). */
#define DFAV_MODE_TYPE_NAME "dfav::Mode/v1"
typedef struct DfavMode {
    DfavHeader header; /* offset 0, 24 bytes */
    uint64_t state_stamp_ns; /* offset 24, 8 bytes */
    uint64_t state_recv_ns; /* offset 32, 8 bytes */
    uint32_t est_mode; /* offset 40, 4 bytes */
    uint32_t law; /* offset 44, 4 bytes */
    uint32_t phase; /* offset 48, 4 bytes */
    uint32_t flags; /* offset 52, 4 bytes */
    double phase_t0; /* offset 56, 8 bytes */
    double reference[16]; /* offset 64, 128 bytes */
} DfavMode;
DFAV_STATIC_ASSERT(sizeof(DfavMode) == 192, "DfavMode: 192 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavMode, header) == 0, "DfavMode.header at 0");
DFAV_STATIC_ASSERT(offsetof(DfavMode, state_stamp_ns) == 24, "DfavMode.state_stamp_ns at 24");
DFAV_STATIC_ASSERT(offsetof(DfavMode, state_recv_ns) == 32, "DfavMode.state_recv_ns at 32");
DFAV_STATIC_ASSERT(offsetof(DfavMode, est_mode) == 40, "DfavMode.est_mode at 40");
DFAV_STATIC_ASSERT(offsetof(DfavMode, law) == 44, "DfavMode.law at 44");
DFAV_STATIC_ASSERT(offsetof(DfavMode, phase) == 48, "DfavMode.phase at 48");
DFAV_STATIC_ASSERT(offsetof(DfavMode, flags) == 52, "DfavMode.flags at 52");
DFAV_STATIC_ASSERT(offsetof(DfavMode, phase_t0) == 56, "DfavMode.phase_t0 at 56");
DFAV_STATIC_ASSERT(offsetof(DfavMode, reference) == 64, "DfavMode.reference at 64");

/* Command k, published by the controller after Mode k (docs/protocol.md, "Command"). */
#define DFAV_COMMAND_TYPE_NAME "dfav::Command/v3"
typedef struct DfavCommand {
    DfavHeader header; /* offset 0, 24 bytes */
    uint64_t state_stamp_ns; /* offset 24, 8 bytes */
    uint64_t state_recv_ns; /* offset 32, 8 bytes */
    uint64_t mode_stamp_ns; /* offset 40, 8 bytes */
    uint64_t mode_recv_ns; /* offset 48, 8 bytes */
    double u_m_cmd; /* offset 56, 8 bytes */
    double u_f; /* offset 64, 8 bytes */
    uint32_t law; /* offset 72, 4 bytes */
    uint32_t sat; /* offset 76, 4 bytes */
    uint32_t flags; /* offset 80, 4 bytes */
    uint32_t order_flags; /* offset 84, 4 bytes */
    double f1; /* offset 88, 8 bytes */
    double f2; /* offset 96, 8 bytes */
    double lambda_hat; /* offset 104, 8 bytes */
    double err[4]; /* offset 112, 32 bytes */
    uint64_t steps_out_of_order; /* offset 144, 8 bytes */
    uint64_t order_redraws; /* offset 152, 8 bytes */
    DfavMode mode; /* offset 160, 192 bytes */
} DfavCommand;
DFAV_STATIC_ASSERT(sizeof(DfavCommand) == 352, "DfavCommand: 352 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, header) == 0, "DfavCommand.header at 0");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, state_stamp_ns) == 24, "DfavCommand.state_stamp_ns at 24");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, state_recv_ns) == 32, "DfavCommand.state_recv_ns at 32");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, mode_stamp_ns) == 40, "DfavCommand.mode_stamp_ns at 40");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, mode_recv_ns) == 48, "DfavCommand.mode_recv_ns at 48");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, u_m_cmd) == 56, "DfavCommand.u_m_cmd at 56");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, u_f) == 64, "DfavCommand.u_f at 64");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, law) == 72, "DfavCommand.law at 72");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, sat) == 76, "DfavCommand.sat at 76");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, flags) == 80, "DfavCommand.flags at 80");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, order_flags) == 84, "DfavCommand.order_flags at 84");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, f1) == 88, "DfavCommand.f1 at 88");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, f2) == 96, "DfavCommand.f2 at 96");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, lambda_hat) == 104, "DfavCommand.lambda_hat at 104");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, err) == 112, "DfavCommand.err at 112");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, steps_out_of_order) == 144, "DfavCommand.steps_out_of_order at 144");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, order_redraws) == 152, "DfavCommand.order_redraws at 152");
DFAV_STATIC_ASSERT(offsetof(DfavCommand, mode) == 160, "DfavCommand.mode at 160");

/* Liveness and progress of one process, on heartbeat/<role> (docs/protocol.md, "Liveness"). */
#define DFAV_HEARTBEAT_TYPE_NAME "dfav::Heartbeat/v1"
typedef struct DfavHeartbeat {
    DfavHeader header; /* offset 0, 24 bytes */
    uint32_t role; /* offset 24, 4 bytes */
    uint32_t pid; /* offset 28, 4 bytes */
    uint32_t life; /* offset 32, 4 bytes */
    uint32_t _pad; /* offset 36, 4 bytes */
    uint64_t step; /* offset 40, 8 bytes */
} DfavHeartbeat;
DFAV_STATIC_ASSERT(sizeof(DfavHeartbeat) == 48, "DfavHeartbeat: 48 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavHeartbeat, header) == 0, "DfavHeartbeat.header at 0");
DFAV_STATIC_ASSERT(offsetof(DfavHeartbeat, role) == 24, "DfavHeartbeat.role at 24");
DFAV_STATIC_ASSERT(offsetof(DfavHeartbeat, pid) == 28, "DfavHeartbeat.pid at 28");
DFAV_STATIC_ASSERT(offsetof(DfavHeartbeat, life) == 32, "DfavHeartbeat.life at 32");
DFAV_STATIC_ASSERT(offsetof(DfavHeartbeat, _pad) == 36, "DfavHeartbeat._pad at 36");
DFAV_STATIC_ASSERT(offsetof(DfavHeartbeat, step) == 40, "DfavHeartbeat.step at 40");

/* A claim of a seat or the launcher's answer (docs/protocol.md, "Joining a seat"); frozen across versions. */
#define DFAV_SEAT_TYPE_NAME "dfav::Seat"
typedef struct DfavSeat {
    uint32_t magic; /* offset 0, 4 bytes */
    uint32_t protocol; /* offset 4, 4 bytes */
    uint32_t role; /* offset 8, 4 bytes */
    uint32_t pid; /* offset 12, 4 bytes */
    uint32_t verdict; /* offset 16, 4 bytes */
    uint32_t timing; /* offset 20, 4 bytes */
    uint32_t state_size; /* offset 24, 4 bytes */
    uint32_t mode_size; /* offset 28, 4 bytes */
    uint32_t command_size; /* offset 32, 4 bytes */
    uint32_t heartbeat_size; /* offset 36, 4 bytes */
} DfavSeat;
DFAV_STATIC_ASSERT(sizeof(DfavSeat) == 40, "DfavSeat: 40 bytes");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, magic) == 0, "DfavSeat.magic at 0");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, protocol) == 4, "DfavSeat.protocol at 4");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, role) == 8, "DfavSeat.role at 8");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, pid) == 12, "DfavSeat.pid at 12");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, verdict) == 16, "DfavSeat.verdict at 16");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, timing) == 20, "DfavSeat.timing at 20");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, state_size) == 24, "DfavSeat.state_size at 24");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, mode_size) == 28, "DfavSeat.mode_size at 28");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, command_size) == 32, "DfavSeat.command_size at 32");
DFAV_STATIC_ASSERT(offsetof(DfavSeat, heartbeat_size) == 36, "DfavSeat.heartbeat_size at 36");

#endif /* DFAV_H */
