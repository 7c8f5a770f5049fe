//! The view layout sent with every recording, so a person opening it sees the bicycle beside
//! the plots that matter instead of the viewer's guess.
//!
//! Layout: the 3D view (left, large) above the text log and documents; on the right the roll
//! and steer plots and a tab group with the error plot first and every other plot group
//! (`plot/<group>/...`) after it. The time panel shows `sim_time`.

use super::TIMELINE;
use crate::trace::RunTrace;
use rerun::blueprint::components::{LoopMode, PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel, Spatial3DView, Tabs,
    TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

/// Entity path of the 3D scene root.
pub const WORLD: &str = "world";
/// Entity path of the text log.
pub const LOG: &str = "log";
/// Entity path prefix of the documents (`doc/scene`, `doc/settings`, `doc/summary`).
pub const DOC: &str = "doc";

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

/// The layout for `trace`: only plot groups that exist get a view, so an analytic-only run or a
/// run without error series has no empty plots.
pub fn layout(trace: &RunTrace, playback: Playback) -> Blueprint {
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
    let plot_view = |g: &str| -> ContainerLike {
        TimeSeriesView::new(title(g))
            .with_origin(format!("plot/{g}"))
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
    let left = Vertical::new([
        Spatial3DView::new("Bicycle").with_origin(WORLD).into(),
        Tabs::new(texts).into(),
    ])
    .with_row_shares([3.0, 1.0]);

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
    Blueprint::new(root)
        .with_auto_layout(false)
        .with_auto_views(false)
        // The views above are the point of the layout; the side panels would take a third of a
        // laptop screen. Both stay one click away.
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_timeline(TIMELINE)
                .with_play_state(play_state)
                .with_loop_mode(LoopMode::Off),
        )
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
