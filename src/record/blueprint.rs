//! The view layout sent with every recording, so a person opening it sees the bicycle beside
//! the plots that matter instead of the viewer's guess.
//!
//! Layout: the 3D view (left, large) above the text log and documents; on the right the roll
//! and steer plots and a tab group with the error plot first and every other plot group
//! (`plot/<group>/...`) after it. The time panel shows `sim_time`.

use super::{RecordError, TIMELINE};
use crate::trace::RunTrace;
use rerun::blueprint::components::{LoopMode, PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
    Spatial3DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_sdk_types::blueprint::archetypes::EyeControls3D;
use rerun::log::LogMsg;
use rerun::{EntityPath, RecordingStream, RecordingStreamBuilder, SeriesLines, StoreKind};

/// Entity path of the 3D scene root.
pub const WORLD: &str = "world";
/// Entity path of the text log.
pub const LOG: &str = "log";
/// Entity path prefix of the documents (`doc/scene`, `doc/settings`, `doc/summary`).
pub const DOC: &str = "doc";

/// Width of every plot line, UI points.
pub const SERIES_LINE_WIDTH: f32 = 1.5;

/// Plot groups with a place of their own in the layout, in the order shown.
const MAIN_GROUPS: [(&str, &str); 2] = [("roll", "Roll"), ("steer", "Steer")];

/// How the time panel should start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Playback {
    /// A finished file: play it once from the start.
    Play,
    /// A live viewer: follow the newest data as it arrives.
    Follow,
}

/// The group of a plot path: `plot/<group>/...` gives `<group>`; anything else gives `None`.
pub fn plot_group(path: &str) -> Option<&str> {
    let mut parts = path.trim_start_matches('/').split('/');
    match (parts.next(), parts.next(), parts.next()) {
        (Some("plot"), Some(group), Some(_)) if !group.is_empty() => Some(group),
        _ => None,
    }
}

/// A title for a plot group: `error` -> `Error`, `contact_force` -> `Contact force`.
fn title(group: &str) -> String {
    let spaced = group.replace(['_', '-'], " ");
    let mut chars = spaced.chars();
    match chars.next() {
        Some(c) => c.to_uppercase().chain(chars).collect(),
        None => String::new(),
    }
}

/// Where the 3D camera starts and what it follows.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Eye position, world, m.
    pub position: [f32; 3],
    /// Point looked at (and orbited), world, m.
    pub look_target: [f32; 3],
    /// Entity the camera follows as it moves (the engine's rear frame).
    pub tracking: Option<String>,
}

/// The layout for `trace`, and the blueprint path of its 3D view (to attach camera settings
/// to). Only plot groups that exist get a view, so an analytic-only run or a run without error
/// series has no empty plots.
pub fn layout(trace: &RunTrace, playback: Playback) -> (Blueprint, Option<EntityPath>) {
    // Plot groups in order of first appearance; paths outside `plot/<group>/` go to "Other".
    let mut groups: Vec<&str> = Vec::new();
    let mut others: Vec<String> = Vec::new();
    for s in &trace.plots {
        match plot_group(&s.path) {
            Some(g) if !groups.contains(&g) => groups.push(g),
            Some(_) => {}
            None => others.push(format!("/{}", s.path.trim_start_matches('/'))),
        }
    }
    // The line width is the same for every series: one view default instead of a value per
    // series in the recording.
    let lines = || SeriesLines::new().with_widths([SERIES_LINE_WIDTH]);
    let plot_view = |g: &str| -> ContainerLike {
        TimeSeriesView::new(title(g))
            .with_origin(format!("plot/{g}"))
            .with_defaults(&lines())
            .into()
    };

    let mut right: Vec<ContainerLike> = MAIN_GROUPS
        .iter()
        .filter(|(g, _)| groups.contains(g))
        .map(|(g, _)| plot_view(g))
        .collect();
    // The error plot first in the tab group (it is where the models part), then the rest.
    let mut tabbed: Vec<ContainerLike> = Vec::new();
    if groups.contains(&"error") {
        tabbed.push(plot_view("error"));
    }
    for g in &groups {
        if *g != "error" && !MAIN_GROUPS.iter().any(|(m, _)| m == g) {
            tabbed.push(plot_view(g));
        }
    }
    if !others.is_empty() {
        tabbed.push(
            TimeSeriesView::new("Other")
                .with_origin("/")
                .with_contents(others)
                .with_defaults(&lines())
                .into(),
        );
    }
    if !tabbed.is_empty() {
        right.push(Tabs::new(tabbed).into());
    }

    let texts: Vec<ContainerLike> = vec![
        TextLogView::new("Log").with_origin(LOG).into(),
        TextDocumentView::new("Summary")
            .with_origin(format!("{DOC}/summary"))
            .into(),
        TextDocumentView::new("Scene")
            .with_origin(format!("{DOC}/scene"))
            .into(),
        TextDocumentView::new("Settings")
            .with_origin(format!("{DOC}/settings"))
            .into(),
    ];
    let view3d: ContainerLike = Spatial3DView::new("Bicycle").with_origin(WORLD).into();
    let view3d_path = match &view3d {
        ContainerLike::View(v) => Some(v.blueprint_path()),
        _ => None,
    };
    let left = Vertical::new([view3d, Tabs::new(texts).into()]).with_row_shares([3.0, 1.0]);

    let root: ContainerLike = if right.is_empty() {
        left.into()
    } else {
        Horizontal::new([left.into(), Vertical::new(right).into()])
            .with_column_shares([1.3, 1.0])
            .into()
    };

    let play_state = match playback {
        Playback::Play => PlayState::Playing,
        Playback::Follow => PlayState::Following,
    };
    let blueprint = Blueprint::new(root)
        .with_auto_layout(false)
        .with_auto_views(false)
        // The views above are the point of the layout; the side panels would take a third of a
        // laptop screen. Both stay one click away.
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                // Collapsed = the play bar and time slider only: the streams tree would take a
                // fifth of the window for little use here.
                .with_state(PanelState::Collapsed)
                .with_timeline(TIMELINE)
                .with_play_state(play_state)
                .with_loop_mode(LoopMode::Off),
        );
    (blueprint, view3d_path)
}

/// Sends the layout of `trace` through `rec`, activated at once, with the 3D view's camera set
/// to `camera`.
///
/// The SDK's [`Blueprint`] builder cannot set view properties such as the 3D eye, so the
/// blueprint is first built into a memory stream, the eye-controls row is added to that same
/// blueprint store, and the lot is forwarded to `rec`, activation command last (the viewer
/// activates a blueprint only once it is complete).
pub fn send(
    rec: &RecordingStream,
    app_id: rerun::ApplicationId,
    trace: &RunTrace,
    playback: Playback,
    camera: Option<&Camera>,
) -> Result<(), RecordError> {
    let built = build(app_id, trace, playback, camera)?;
    built.send(rec);
    Ok(())
}

/// A layout built and ready to send ([`build`]).
pub struct Built {
    msgs: Vec<LogMsg>,
    activation: rerun::external::re_log_types::BlueprintActivationCommand,
}

impl Built {
    /// Sends the layout through `rec`, activation last.
    pub fn send(self, rec: &RecordingStream) {
        rec.send_blueprint(self.msgs, self.activation);
    }
}

/// Builds the layout of [`send`] without sending it (building costs a few milliseconds, so a
/// file recording builds it on a second thread while the data is logged).
pub fn build(
    app_id: rerun::ApplicationId,
    trace: &RunTrace,
    playback: Playback,
    camera: Option<&Camera>,
) -> Result<Built, RecordError> {
    let (blueprint, view3d) = layout(trace, playback);
    let (mem, storage) = RecordingStreamBuilder::new(app_id)
        .send_properties(false)
        .memory()?;
    blueprint.send(
        &mem,
        BlueprintActivation {
            make_active: true,
            make_default: true,
        },
    )?;
    mem.flush_blocking()
        .map_err(|e| RecordError::Rerun(e.to_string()))?;
    let mut msgs = Vec::new();
    let mut activation = None;
    for msg in storage.take() {
        match msg {
            LogMsg::BlueprintActivationCommand(cmd) => activation = Some(cmd),
            m if m.store_id().kind() == StoreKind::Blueprint => msgs.push(m),
            _ => {} // the memory stream's own recording store
        }
    }
    let Some(activation) = activation else {
        return Err(RecordError::Rerun(
            "the blueprint builder sent no activation".into(),
        ));
    };
    if let (Some(camera), Some(view3d)) = (camera, view3d) {
        let (extra, extra_storage) =
            RecordingStreamBuilder::from_store_id(&activation.blueprint_id)
                .send_properties(false)
                .memory()?;
        // Blueprint rows live on the "blueprint" timeline at 0, as the SDK's own do.
        extra.set_time_sequence("blueprint", 0);
        let mut eye = EyeControls3D::new()
            .with_position(camera.position)
            .with_look_target(camera.look_target)
            .with_eye_up([0.0, 0.0, 1.0]);
        if let Some(t) = &camera.tracking {
            eye = eye.with_tracking_entity(t.as_str());
        }
        extra.log(format!("{view3d}/EyeControls3D"), &eye)?;
        extra
            .flush_blocking()
            .map_err(|e| RecordError::Rerun(e.to_string()))?;
        msgs.extend(
            extra_storage
                .take()
                .into_iter()
                .filter(|m| matches!(m, LogMsg::ArrowMsg(..))),
        );
    }
    Ok(Built { msgs, activation })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plot_groups_and_titles() {
        assert_eq!(plot_group("plot/roll/engine"), Some("roll"));
        assert_eq!(plot_group("/plot/error/huang/roll"), Some("error"));
        assert_eq!(plot_group("plot/roll"), None);
        assert_eq!(plot_group("other/x/y"), None);
        assert_eq!(title("contact_force"), "Contact force");
    }
}
