//! The default layout sent with every stream: the scene large on the left with the event log under
//! it, plots grouped by topic in tabs on the right.

use crate::content::{paths, SIM_TIME};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, ContainerLike, Horizontal, Spatial2DView, Tabs,
    TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::{RecordingStream, RecordingStreamResult};

fn plot(name: &str, paths: &[&str]) -> ContainerLike {
    TimeSeriesView::new(name)
        .with_origin("/")
        .with_contents(paths.iter().map(|p| format!("+ /{p}")))
        .into()
}

fn column(name: &str, views: Vec<ContainerLike>) -> ContainerLike {
    Vertical::new(views).with_name(name).into()
}

/// The layout.
pub fn layout() -> Blueprint {
    let scene = Spatial2DView::new("scene").with_origin("/scene");
    let events = TextLogView::new("events").with_origin("/events");
    let legend = TextDocumentView::new("legend").with_origin(format!("/{}", paths::LEGEND));
    let left = Vertical::new([
        scene.into(),
        Tabs::new([events.into(), legend.into()]).into(),
    ])
    .with_row_shares([3.0, 1.0]);
    let plots = Tabs::new([
        column(
            "states",
            vec![
                plot(
                    "position x, z (and as measured)",
                    &["plots/states/position", "plots/sensors/position"],
                ),
                plot(
                    "attitude phi, theta (and as measured)",
                    &["plots/states/attitude", "plots/sensors/attitude"],
                ),
                plot(
                    "velocities",
                    &["plots/states/velocity", "plots/states/rates"],
                ),
                plot(
                    "contact alpha, beta",
                    &["plots/states/contact", "plots/states/contact_rates"],
                ),
            ],
        ),
        column(
            "inputs",
            vec![
                plot("thrust u_c vs u_M", &["plots/inputs/thrust"]),
                plot("flap u_F", &["plots/inputs/flap"]),
                plot("virtual inputs F1, F2", &["plots/inputs/virtual"]),
            ],
        ),
        column(
            "forces & guards",
            vec![
                plot("guards F_X, F_Z", &["plots/forces/guards"]),
                plot("reactions N, N_g", &["plots/forces/reactions"]),
            ],
        ),
        column(
            "tracking",
            vec![
                plot("free-flight errors", &["plots/tracking/position"]),
                plot("wall errors", &["plots/tracking/wall"]),
            ],
        ),
        column(
            "adaptive",
            vec![plot("lambda_hat vs lambda_V", &["plots/adaptive/lambda"])],
        ),
        column(
            "timing",
            vec![
                plot(
                    "per-hop latency [us]",
                    &[
                        "plots/timing/hop_state_us",
                        "plots/timing/hop_mode_us",
                        "plots/timing/hop_command_us",
                    ],
                ),
                plot("closed loop [us]", &["plots/timing/loop_us"]),
                plot("deadline misses", &[paths::DEADLINE_MISSES]),
                plot(
                    "compute [us]",
                    &[
                        "plots/timing/supervisor_compute_us",
                        "plots/timing/controller_compute_us",
                        "plots/timing/plant_compute_us",
                    ],
                ),
                plot(
                    "jitter [us]",
                    &[
                        "plots/timing/wake_jitter_us",
                        "plots/timing/period_jitter_us",
                    ],
                ),
            ],
        ),
    ]);
    Blueprint::new(Horizontal::new([left.into(), plots.into()]).with_column_shares([3.0, 2.0]))
        .with_time_panel(TimePanel::new().with_timeline(SIM_TIME))
}

/// Send the layout on `rec`, active and default for the application.
pub fn send(rec: &RecordingStream) -> RecordingStreamResult<()> {
    layout().send(
        rec,
        BlueprintActivation {
            make_active: true,
            make_default: true,
        },
    )
}
