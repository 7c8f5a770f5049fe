//! Turns a finished run ([`RunTrace`]) into a Rerun recording a person wants to look at.
//!
//! What the recording holds (entity paths):
//! - `world`: the 3D scene, z up. `world/ground` (a flat slab with a 1 m grid),
//!   `world/engine/{rear_frame,front_frame,rear_wheel,front_wheel}` (one `Transform3D` per
//!   sample, static child shapes: frame tubes, rider ellipsoid, fork, wheels, steer axis, body
//!   mass centres), `world/engine/mass_centre`, `world/engine/contact/{rear,front}` and their
//!   growing tracks `world/engine/track/{rear,front}/{past,recent}`, and one translucent ghost
//!   per analytic model under `world/ghost/<model>/...`.
//! - every [`PlotSeries`] at its own path (`plot/roll/engine`, ...), named and coloured by
//!   source ([`shapes::source_colour`]), in a shade of it where its plot has that colour
//!   already ([`blueprint::series_colours`]).
//! - `log`: a `TextLog` of the scene, the settings, the events and the summary.
//! - `doc/{scene,settings,summary}`: `TextDocument`s.
//! - a blueprint ([`blueprint::layout`]): 3D view beside the roll, steer and error plots and
//!   the log, time panel on `sim_time`.
//!
//! Everything on the sample grid is sent column-wise (`send_columns`, one chunk per entity),
//! which is far cheaper than one `log` call per sample.
//!
//! Files are written to a temporary file next to the target and renamed into place only once
//! the stream is closed and its footer is on disk: a failure, an error return or a panic never
//! leaves a half-written `.rrd` behind ([`check_output_path`] catches unwritable paths before a
//! run even starts).

pub mod axes;
pub mod blueprint;
pub mod demo;
pub mod shapes;

use crate::bicycle::geometry::BicyclePose;
use crate::trace::{PlotSeries, RunTrace};
use nalgebra::Isometry3;
use rerun::external::re_log_encoding::{Decodable as _, DecoderApp, StreamFooter};
use rerun::log::{Chunk, LogMsg};
use rerun::{
    Arrows3D, Boxes3D, Color, Ellipsoids3D, EntityPath, FillMode, LineStrips3D, MediaType,
    Points3D, RecordingStream, RecordingStreamBuilder, Scalars, SerializedComponentColumn,
    SeriesLines, TextDocument, TextLog, TimeColumn, Transform3D, ViewCoordinates,
};
use shapes::{source_colour, with_alpha, BikeShapes, Rgba};
use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::fs::File;
use std::io::{Read as _, Seek as _, SeekFrom};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Name of the timeline every sample is logged on (seconds of simulated time).
pub const TIMELINE: &str = "sim_time";

/// Default application id.
pub const APPLICATION_ID: &str = "bikecheck";

/// Install hint shown when no viewer can be started.
pub const INSTALL_HINT: &str =
    "install the viewer with `pip install rerun-sdk==0.36.*` or `cargo install rerun-cli --version 0.36.*`";

/// How long a live viewer may take to accept the data before recording gives up.
const VIEWER_FLUSH_TIMEOUT: Duration = Duration::from_secs(30);

/// Where the recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// An `.rrd` file, written atomically (temporary file + rename).
    File(PathBuf),
    /// A new viewer process (`rerun` on `PATH`), or the one already listening on rerun's
    /// default port.
    Spawn,
    /// A running viewer at this address: a `rerun+http://host:port/proxy` URL, or `host:port`;
    /// empty means rerun's default ([`rerun::DEFAULT_CONNECT_URL`]).
    Connect(String),
}

/// How to record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordSettings {
    /// Where the recording goes.
    pub sink: Sink,
    /// Rerun application id; the viewer groups recordings and remembers layouts by it.
    pub application_id: String,
    /// Log every `every`-th sample (and always the last); 0 and 1 both mean every sample. The
    /// caller normally downsamples the trace itself; this is for quick looks at long runs.
    pub every: usize,
}

impl RecordSettings {
    /// Settings for `sink` with the default application id, logging every sample.
    pub fn new(sink: Sink) -> Self {
        RecordSettings {
            sink,
            application_id: APPLICATION_ID.to_owned(),
            every: 1,
        }
    }

    /// Settings writing to the file `path`.
    pub fn file(path: impl Into<PathBuf>) -> Self {
        Self::new(Sink::File(path.into()))
    }
}

/// What a recording wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSummary {
    /// The file written ([`Sink::File`] only).
    pub file: Option<PathBuf>,
    /// Its size, bytes ([`Sink::File`] only).
    pub file_bytes: Option<u64>,
    /// Samples logged (after [`RecordSettings::every`]).
    pub samples: usize,
    /// Plot series logged.
    pub plot_series: usize,
    /// Ghost models drawn.
    pub ghosts: usize,
    /// Wall time of the whole recording, including closing the file.
    pub elapsed: Duration,
    /// Things the recording repaired and the user should know about (non-finite poses held at
    /// the last finite one, ...).
    pub notes: Vec<String>,
}

/// Why a recording failed. No variant leaves a partial file behind.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The output path cannot be written.
    #[error("cannot write the recording to {path:?}: {reason}")]
    OutputPath {
        /// The path asked for.
        path: PathBuf,
        /// Why not.
        reason: String,
    },
    /// A per-sample vector does not have one entry per sample time.
    #[error("{what} has {got} entries but the trace has {expected} sample times")]
    LengthMismatch {
        /// Which vector (`engine_poses`, `ghost_poses[huang]`, `plot series plot/roll/engine`).
        what: String,
        /// Number of sample times.
        expected: usize,
        /// Number of entries.
        got: usize,
    },
    /// The time grid is not finite and non-decreasing.
    #[error("sample time {index} is {value}: times must be finite and non-decreasing")]
    BadTime {
        /// Index of the offending sample.
        index: usize,
        /// Its value, s.
        value: f64,
    },
    /// A plot path is not a valid entity path, or is used twice.
    #[error("plot path {path:?}: {reason}")]
    BadPath {
        /// The path.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// No viewer could be started or reached.
    #[error("{0}")]
    Viewer(String),
    /// The Rerun SDK failed (serialisation, stream set-up, flushing).
    #[error("rerun: {0}")]
    Rerun(String),
    /// Reading or writing a file failed.
    #[error("{path:?}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// An `.rrd` file could not be decoded.
    #[error("decoding {path:?}: {reason}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

impl From<rerun::RecordingStreamError> for RecordError {
    fn from(e: rerun::RecordingStreamError) -> Self {
        RecordError::Rerun(e.to_string())
    }
}

impl From<rerun::SerializationError> for RecordError {
    fn from(e: rerun::SerializationError) -> Self {
        RecordError::Rerun(e.to_string())
    }
}

/// Checks, before a run, that a recording can be written to `path`: the path is not a
/// directory, its directory exists, and a file can be created there (tried with a probe file
/// that is removed at once). Leaves nothing behind.
pub fn check_output_path(path: &Path) -> Result<(), RecordError> {
    let fail = |reason: String| RecordError::OutputPath {
        path: path.to_owned(),
        reason,
    };
    if path.as_os_str().is_empty() {
        return Err(fail("the path is empty".into()));
    }
    if path.file_name().is_none() {
        return Err(fail("the path has no file name".into()));
    }
    if path.is_dir() {
        return Err(fail("it is a directory".into()));
    }
    let dir = crate::output::parent_dir(path);
    match std::fs::metadata(&dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(fail(format!("{} is not a directory", dir.display()))),
        Err(e) => {
            return Err(fail(format!(
                "directory {} does not exist ({e})",
                dir.display()
            )))
        }
    }
    // Permission bits do not tell the whole story (read-only mounts, ACLs, root): try it.
    crate::output::check_writable(path)
        .map_err(|e| fail(format!("cannot create a file in {}: {e}", dir.display())))
}

/// What the recording's sink writes to: the encoder over the pending output, and the first
/// write error, kept for [`PendingFile::commit`] to report.
struct RrdWriterState {
    encoder: Option<rerun::external::re_log_encoding::Encoder<crate::output::PendingOutput>>,
    error: Option<String>,
}

/// A Rerun log sink that encodes `.rrd` into a [`crate::output::PendingOutput`].
///
/// Rerun's own file sink writes on a thread of its own and only logs a write error; on a full
/// disk its flush could then wait forever (a run hung at 0 % CPU). Here a write error is kept
/// and every later message dropped, so the flush returns at once and the commit reports the
/// error, naming the file.
struct RrdWriter {
    state: std::sync::Arc<std::sync::Mutex<RrdWriterState>>,
}

impl RrdWriter {
    fn lock(&self) -> std::sync::MutexGuard<'_, RrdWriterState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl rerun::sink::LogSink for RrdWriter {
    fn send(&self, msg: LogMsg) {
        let mut st = self.lock();
        if st.error.is_some() {
            return;
        }
        if let Some(enc) = st.encoder.as_mut() {
            if let Err(e) = enc.append(&msg) {
                st.error = Some(e.to_string());
                // Dropping the encoder drops the pending output, which removes its temporary
                // file: nothing more is written to a disk that is full.
                if let Some(enc) = st.encoder.take() {
                    if let Ok(out) = enc.into_inner() {
                        drop(out);
                    }
                }
            }
        }
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), rerun::sink::SinkFlushError> {
        let mut st = self.lock();
        if let Some(e) = &st.error {
            return Err(rerun::sink::SinkFlushError::failed(e.clone()));
        }
        if let Some(enc) = st.encoder.as_mut() {
            if let Err(e) = enc.flush_blocking() {
                let msg = e.to_string();
                st.error = Some(msg.clone());
                return Err(rerun::sink::SinkFlushError::failed(msg));
            }
        }
        Ok(())
    }
}

/// An `.rrd` being written through [`crate::output::PendingOutput`]. Dropping it without
/// [`PendingFile::commit`] (error return, panic) closes the stream and removes the temporary
/// file, so no partial recording survives.
struct PendingFile {
    target: PathBuf,
    state: std::sync::Arc<std::sync::Mutex<RrdWriterState>>,
    stream: Option<RecordingStream>,
}

impl PendingFile {
    /// Opens the stream on a fresh pending output for `target`.
    fn create(target: &Path, builder: RecordingStreamBuilder) -> Result<Self, RecordError> {
        use rerun::external::re_log_encoding::rrd::{CrateVersion, EncodingOptions};
        let out =
            crate::output::PendingOutput::create(target).map_err(|e| RecordError::OutputPath {
                path: target.to_owned(),
                reason: e.to_string(),
            })?;
        let encoder = rerun::external::re_log_encoding::Encoder::new_eager(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            out,
        )
        .map_err(|e| RecordError::Rerun(format!("starting {}: {e}", target.display())))?;
        let state = std::sync::Arc::new(std::sync::Mutex::new(RrdWriterState {
            encoder: Some(encoder),
            error: None,
        }));
        let stream = builder.buffered()?;
        stream.set_sink(Box::new(RrdWriter {
            state: state.clone(),
        }));
        Ok(PendingFile {
            target: target.to_owned(),
            state,
            stream: Some(stream),
        })
    }

    fn stream(&self) -> Result<&RecordingStream, RecordError> {
        self.stream
            .as_ref()
            .ok_or_else(|| RecordError::Rerun("stream already closed".into()))
    }

    /// Flushes the stream, writes the footer and returns the finished output, not yet under
    /// its name (for publishing with other outputs).
    fn finish(mut self) -> Result<crate::output::PendingOutput, RecordError> {
        let fail = |msg: String| RecordError::Rerun(msg);
        if let Some(stream) = self.stream.take() {
            let flushed = stream.flush_blocking();
            drop(stream);
            if let Err(e) = flushed {
                let st = self.state.lock().unwrap_or_else(|p| p.into_inner());
                return Err(fail(st.error.clone().unwrap_or_else(|| {
                    format!("writing {}: {e}", self.target.display())
                })));
            }
        }
        let mut st = self.state.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(e) = &st.error {
            return Err(fail(e.clone()));
        }
        let Some(mut enc) = st.encoder.take() else {
            return Err(fail(format!(
                "{}: the stream was closed",
                self.target.display()
            )));
        };
        enc.finish().map_err(|e| fail(e.to_string()))?;
        let mut out = enc.into_inner().map_err(|e| fail(e.to_string()))?;
        use std::io::Write as _;
        out.flush().map_err(|e| fail(e.to_string()))?;
        if let Some(temp) = out.temp_path() {
            if !has_valid_footer(temp)? {
                return Err(fail(format!(
                    "{} has no valid footer after closing the stream",
                    self.target.display()
                )));
            }
        }
        Ok(out)
    }

    /// Closes the stream, checks the footer, and moves the file into place. Returns the file
    /// size.
    fn commit(self) -> Result<u64, RecordError> {
        let target = self.target.clone();
        self.finish()?.commit().map_err(|source| RecordError::Io {
            path: target,
            source,
        })
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        // Close the stream first, then drop the encoder: its pending output removes the
        // temporary file.
        drop(self.stream.take());
        let mut st = self.state.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(enc) = st.encoder.take() {
            // The encoder's own drop would write a footer to a file about to go.
            drop(enc.into_inner());
        }
    }
}

/// Records `trace` to the sink in `settings`.
///
/// The trace is checked as it is logged: a per-sample vector of the wrong length, a bad time
/// grid or a bad plot path is a [`RecordError`], never a panic, and for [`Sink::File`] leaves
/// no file behind. Non-finite poses (a run that blew up) are recorded anyway, each body held
/// at its last finite pose, and reported in [`RecordSummary::notes`].
///
/// `engine_poses` and `mass_centre` may be empty (an analytic-only run); otherwise they need
/// one entry per sample time. Each ghost and each plot series has one entry per sample time,
/// or fewer: a model that stopped early (its state overflowed) has entries for the first
/// sample times only, and is logged up to there, so its ghost and its series simply end where
/// the model stopped. More entries than sample times is an error.
pub fn record(trace: &RunTrace, settings: &RecordSettings) -> Result<RecordSummary, RecordError> {
    let (mut summary, staged) = record_staged(trace, settings)?;
    if let Some(out) = staged {
        let target = out.target().to_owned();
        summary.file_bytes = Some(out.commit().map_err(|source| RecordError::Io {
            path: target,
            source,
        })?);
    }
    Ok(summary)
}

/// As [`record`], but a [`Sink::File`] recording is returned finished and not yet under its
/// name, to be published with the command's other outputs ([`crate::output::Publication`]).
/// `file_bytes` is then the size written.
pub fn record_staged(
    trace: &RunTrace,
    settings: &RecordSettings,
) -> Result<(RecordSummary, Option<crate::output::PendingOutput>), RecordError> {
    let start = Instant::now();
    let mut staged = None;
    let plan = Plan::new(trace, settings.every)?;
    let playback = match settings.sink {
        Sink::File(_) => blueprint::Playback::Play,
        Sink::Spawn | Sink::Connect(_) => blueprint::Playback::Follow,
    };
    let app_id = if settings.application_id.trim().is_empty() {
        APPLICATION_ID.to_owned()
    } else {
        settings.application_id.clone()
    };
    let app_id = rerun::ApplicationId::try_from(app_id.clone())
        .map_err(|e| RecordError::Rerun(format!("application id {app_id:?}: {e}")))?;
    let builder = RecordingStreamBuilder::new(app_id.clone())
        // The caller asked for a recording: the `RERUN=off` environment switch must not
        // silently turn it into nothing.
        .enabled(true)
        .recording_name(trace.scene_name.clone());
    let camera = camera_for(trace);
    let send_blueprint = |rec: &RecordingStream| {
        blueprint::send(rec, app_id.clone(), trace, playback, camera.as_ref())
    };

    let mut summary = RecordSummary {
        file: None,
        file_bytes: None,
        samples: plan.idx.len(),
        plot_series: trace.plots.len(),
        ghosts: trace.ghost_poses.len(),
        elapsed: Duration::ZERO,
        notes: Vec::new(),
    };
    match &settings.sink {
        Sink::File(path) => {
            check_output_path(path)?;
            let pending = PendingFile::create(path, builder)?;
            let rec = pending.stream()?;
            // The layout is built on a second thread while the data is logged (the file's
            // reader sees it whole either way; a live viewer gets it first, below).
            let (layout, notes) = std::thread::scope(|scope| {
                let layout = scope
                    .spawn(|| blueprint::build(app_id.clone(), trace, playback, camera.as_ref()));
                let notes = log_run(rec, trace, &plan);
                (layout.join(), notes)
            });
            summary.notes = notes?;
            layout
                .map_err(|_| RecordError::Rerun("building the view layout panicked".into()))??
                .send(rec);
            let out = pending.finish()?;
            summary.file_bytes = Some(out.written());
            staged = Some(out);
            summary.file = Some(path.clone());
        }
        Sink::Spawn => {
            if find_on_path("rerun").is_none() {
                return Err(RecordError::Viewer(format!(
                    "cannot open the Rerun viewer: no `rerun` executable on PATH; {INSTALL_HINT}, \
                     or record to a file with an .rrd path"
                )));
            }
            let stream = builder
                .spawn()
                .map_err(|e| RecordError::Viewer(format!("cannot start the viewer: {e}")))?;
            summary.notes =
                stream_live(stream, trace, &plan, &send_blueprint, "the spawned viewer")?;
        }
        Sink::Connect(addr) => {
            let url = connect_url(addr);
            // Without a listener the SDK would retry, and block forever when the stream is
            // dropped: fail fast instead, with the way out.
            probe_viewer(&url)?;
            let stream = builder.connect_grpc_opts(url.clone()).map_err(|e| {
                RecordError::Viewer(format!("cannot connect to a viewer at {url}: {e}"))
            })?;
            summary.notes = stream_live(stream, trace, &plan, &send_blueprint, &url)?;
        }
    }
    summary.elapsed = start.elapsed();
    Ok((summary, staged))
}

/// Write a recording made by `log` to the file `path`, atomically (temporary file, footer
/// checked, rename), as [`record`] does for runs; used for recordings other than a run's (e.g. a
/// sweep's maps). Returns the file size, bytes.
pub fn record_file_with(
    path: &Path,
    recording_name: &str,
    log: impl FnOnce(&RecordingStream) -> Result<(), RecordError>,
) -> Result<u64, RecordError> {
    check_output_path(path)?;
    let builder = RecordingStreamBuilder::new(APPLICATION_ID)
        .enabled(true)
        .recording_name(recording_name.to_owned());
    let pending = PendingFile::create(path, builder)?;
    log(pending.stream()?)?;
    pending.commit()
}

/// Send `root` as the recording's active and default layout ([`blueprint::still_layout`]):
/// used by the recordings that are not a run's (sweeps, stability studies).
pub fn send_layout(
    rec: &RecordingStream,
    root: impl Into<rerun::blueprint::ContainerLike>,
) -> Result<(), RecordError> {
    use rerun::blueprint::BlueprintActivation;
    blueprint::still_layout(root)
        .send(
            rec,
            BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        )
        .map_err(|e| RecordError::Rerun(e.to_string()))
}

/// The 3D camera: behind and to the right of the bicycle's start, above the rider. With an
/// engine run the view looks through [`CHASE_CAMERA`], which follows the bicycle; without one,
/// the first ghost is tracked.
fn camera_for(trace: &RunTrace) -> Option<blueprint::Camera> {
    let (poses, entity) = if !trace.engine_poses.is_empty() {
        (&trace.engine_poses, format!("/{CHASE_CAMERA}"))
    } else {
        let (name, poses) = trace.ghost_poses.first()?;
        (
            poses,
            format!(
                "/{}/ghost/{}/rear_frame/tubes",
                blueprint::WORLD,
                path_part(name)
            ),
        )
    };
    let start = poses.iter().find(|p| {
        p.rear_frame
            .translation
            .vector
            .iter()
            .all(|c| c.is_finite())
    })?;
    let hub = start.rear_frame.translation.vector;
    // Look at the middle of the bicycle, from 4 m behind-right and 2.5 m up, in the bicycle's
    // initial heading.
    let fwd = start.rear_frame.rotation * nalgebra::Vector3::x();
    let fwd = nalgebra::Vector3::new(fwd.x, fwd.y, 0.0)
        .try_normalize(1e-9)
        .unwrap_or(nalgebra::Vector3::x());
    let right = nalgebra::Vector3::new(fwd.y, -fwd.x, 0.0);
    let w = trace.bicycle.wheelbase.abs().clamp(0.3, 5.0);
    let target = hub + fwd * (0.5 * w) + nalgebra::Vector3::new(0.0, 0.0, 0.3);
    let eye =
        target - fwd * (2.5 * w) + right * (3.0 * w) + nalgebra::Vector3::new(0.0, 0.0, 1.8 * w);
    let f = |v: nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    Some(blueprint::Camera {
        position: f(eye),
        look_target: f(target),
        tracking: Some(entity),
    })
}

/// Logs the run to a live viewer and waits until it has taken the data.
///
/// The SDK's gRPC client blocks forever on drop while it holds undelivered data (a viewer that
/// went away). On any failure the stream is therefore dropped on a detached thread, so the
/// caller gets its error at once; that thread ends with the process.
fn stream_live(
    stream: RecordingStream,
    trace: &RunTrace,
    plan: &Plan,
    send_blueprint: &dyn Fn(&RecordingStream) -> Result<(), RecordError>,
    target: &str,
) -> Result<Vec<String>, RecordError> {
    let result = send_blueprint(&stream)
        .and_then(|()| log_run(&stream, trace, plan))
        .and_then(|notes| {
            stream
                .flush_with_timeout(VIEWER_FLUSH_TIMEOUT)
                .map(|()| notes)
                .map_err(|e| {
                    RecordError::Viewer(format!(
                "{target} did not take the data ({e}); is a viewer running? start one with `rerun` \
                 ({INSTALL_HINT})"
            ))
                })
        });
    if result.is_ok() {
        drop(stream);
    } else {
        std::thread::spawn(move || drop(stream));
    }
    result
}

/// Checks that something accepts TCP connections at the host and port of a viewer URL.
/// Check, before a run starts, that the sink can take a recording: the file can be written,
/// `rerun` is on PATH for [`Sink::Spawn`], a viewer listens for [`Sink::Connect`].
pub fn check_sink(sink: &Sink) -> Result<(), RecordError> {
    match sink {
        Sink::File(path) => check_output_path(path),
        Sink::Spawn => match find_on_path("rerun") {
            Some(_) => Ok(()),
            None => Err(RecordError::Viewer(format!(
                "cannot open the Rerun viewer: no `rerun` executable on PATH; {INSTALL_HINT}, \
                 or record to a file with an .rrd path"
            ))),
        },
        Sink::Connect(addr) => probe_viewer(&connect_url(addr)),
    }
}

fn probe_viewer(url: &str) -> Result<(), RecordError> {
    use std::net::{TcpStream, ToSocketAddrs as _};
    let fail = |why: String| {
        RecordError::Viewer(format!(
            "no Rerun viewer is listening at {url} ({why}); start one with `rerun` ({INSTALL_HINT}), \
             or record to an .rrd file"
        ))
    };
    let rest = url.split_once("://").map_or(url, |(_, r)| r);
    let authority = rest.split('/').next().unwrap_or(rest);
    let default_port = if url.starts_with("rerun+https") {
        443
    } else {
        80
    };
    let with_port = if authority
        .rsplit_once(':')
        .is_some_and(|(_, p)| p.parse::<u16>().is_ok())
    {
        authority.to_owned()
    } else {
        format!("{authority}:{default_port}")
    };
    let addrs: Vec<_> = with_port
        .to_socket_addrs()
        .map_err(|e| fail(e.to_string()))?
        .collect();
    let mut last = String::from("no address");
    for a in addrs {
        match TcpStream::connect_timeout(&a, Duration::from_secs(3)) {
            Ok(_) => return Ok(()),
            Err(e) => last = e.to_string(),
        }
    }
    Err(fail(last))
}

/// A viewer URL from what the user typed: empty is rerun's default, `host:port` gets the
/// scheme and `/proxy` rerun expects, anything else is passed through (and rerun reports it
/// if it is not a proxy URL).
pub fn connect_url(addr: &str) -> String {
    let addr = addr.trim();
    if addr.is_empty() {
        rerun::DEFAULT_CONNECT_URL.to_owned()
    } else if addr.contains("://") {
        addr.to_owned()
    } else {
        format!("rerun+http://{}/proxy", addr.trim_end_matches('/'))
    }
}

/// Full path of an executable `name` on `PATH`, if any.
fn find_on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| {
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt as _;
                p.metadata()
                    .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
                    .unwrap_or(false)
            }
            #[cfg(not(unix))]
            {
                p.is_file() || p.with_extension("exe").is_file()
            }
        })
}

/// Which samples to log, checked against the trace's shape.
struct Plan {
    /// Indices into the trace's sample vectors.
    idx: Vec<usize>,
    /// Their times, s.
    times: Vec<f64>,
}

impl Plan {
    fn new(trace: &RunTrace, every: usize) -> Result<Self, RecordError> {
        let n = trace.time.len();
        let mut prev = f64::NEG_INFINITY;
        for (index, &value) in trace.time.iter().enumerate() {
            if !value.is_finite() || value < prev {
                return Err(RecordError::BadTime { index, value });
            }
            prev = value;
        }
        let check = |what: String, got: usize, may_be_empty: bool| {
            if got == n || (may_be_empty && got == 0) {
                Ok(())
            } else {
                Err(RecordError::LengthMismatch {
                    what,
                    expected: n,
                    got,
                })
            }
        };
        // A model's ghost may end early (the model stopped); it may not outrun the grid.
        let check_prefix = |what: String, got: usize| {
            if got <= n {
                Ok(())
            } else {
                Err(RecordError::LengthMismatch {
                    what,
                    expected: n,
                    got,
                })
            }
        };
        check("engine_poses".into(), trace.engine_poses.len(), true)?;
        check("mass_centre".into(), trace.mass_centre.len(), true)?;
        for (name, poses) in &trace.ghost_poses {
            check_prefix(format!("ghost_poses[{name}]"), poses.len())?;
        }
        let mut seen = HashSet::new();
        for s in &trace.plots {
            entity_path(&s.path)?;
            if !seen.insert(s.path.trim_start_matches('/')) {
                return Err(RecordError::BadPath {
                    path: s.path.clone(),
                    reason: "used by two series".into(),
                });
            }
        }
        let every = every.max(1);
        let mut idx: Vec<usize> = (0..n).step_by(every).collect();
        if n > 0 && idx.last() != Some(&(n - 1)) {
            idx.push(n - 1);
        }
        let times = idx.iter().map(|&i| trace.time[i]).collect();
        Ok(Plan { idx, times })
    }

    fn time_column(&self) -> TimeColumn {
        TimeColumn::new_duration_secs(TIMELINE, self.times.iter().copied())
    }

    /// Sends per-sample columns (one row per planned sample) to `path`.
    fn send(
        &self,
        rec: &RecordingStream,
        path: impl Into<EntityPath>,
        columns: impl IntoIterator<Item = SerializedComponentColumn>,
    ) -> Result<(), RecordError> {
        if self.idx.is_empty() {
            return Ok(());
        }
        rec.send_columns(path, [self.time_column()], columns)?;
        Ok(())
    }
}

/// A strictly parsed entity path (what the user will see in the viewer).
fn entity_path(path: &str) -> Result<EntityPath, RecordError> {
    EntityPath::parse_strict(path).map_err(|e| RecordError::BadPath {
        path: path.to_owned(),
        reason: e.to_string(),
    })
}

/// A model name as one entity path part (escaped: `my model/v2` stays one level).
fn path_part(name: &str) -> String {
    rerun::EntityPathPart::new(name).escaped_string()
}

/// Logs everything; returns the notes for the summary.
fn log_run(
    rec: &RecordingStream,
    trace: &RunTrace,
    plan: &Plan,
) -> Result<Vec<String>, RecordError> {
    let mut notes = Vec::new();
    rec.log_static(blueprint::WORLD, &ViewCoordinates::RIGHT_HAND_Z_UP())?;
    log_documents(rec, trace)?;
    log_ground(rec, trace)?;

    let shapes = BikeShapes::of(&trace.bicycle);
    if !trace.engine_poses.is_empty() {
        let style = BikeStyle::engine();
        let base = format!("{}/engine", blueprint::WORLD);
        log_bike_shapes(rec, &base, &shapes, &style, None)?;
        let poses = plan.pick(&trace.engine_poses);
        notes.extend(log_bike_motion(rec, plan, &base, &poses, "engine", true)?);
        log_contacts(rec, plan, &base, &poses, &style)?;
        log_chase_camera(rec, plan, trace, &poses)?;
    }
    if !trace.mass_centre.is_empty() {
        let path = format!("{}/engine/mass_centre", blueprint::WORLD);
        let points: Vec<[f32; 3]> = held_finite(
            plan.idx
                .iter()
                .map(|&i| trace.mass_centre[i].map(|c| c as f32))
                .collect(),
            |p: &[f32; 3]| p.iter().all(|c| c.is_finite()),
            [0.0; 3],
        )
        .0;
        rec.log_static(
            path.as_str(),
            &Points3D::update_fields()
                .with_radii([0.05])
                .with_colors([Color::from_rgb(255, 215, 0)]),
        )?;
        plan.send(
            rec,
            path.as_str(),
            Points3D::update_fields()
                .with_positions(points)
                .columns_of_unit_batches()?,
        )?;
    }
    for (name, ghost) in &trace.ghost_poses {
        let style = BikeStyle::ghost(name);
        let base = format!("{}/ghost/{}", blueprint::WORLD, path_part(name));
        let plan = &plan.prefix(ghost.len());
        let poses = plan.pick(ghost);
        // The models have no wheel angle: a ghost's wheels are fixed to its frames (a static
        // child transform each), which also halves the ghost's per-sample data.
        let wheels = poses.first().map(GhostWheels::of).unwrap_or_default();
        log_bike_shapes(rec, &base, &shapes, &style, Some(&wheels))?;
        notes.extend(log_bike_motion(rec, plan, &base, &poses, name, false)?);
    }
    let colours = blueprint::series_colours(trace);
    for (series, colour) in trace.plots.iter().zip(colours) {
        log_series(rec, plan, trace, series, colour)?;
    }
    log_text(rec, trace, plan)?;
    Ok(notes)
}

impl Plan {
    fn pick<T: Copy>(&self, v: &[T]) -> Vec<T> {
        self.idx.iter().map(|&i| v[i]).collect()
    }

    /// The planned samples that lie among the first `len` sample times: the plan of a model
    /// that stopped early, whose entries end there.
    fn prefix(&self, len: usize) -> Plan {
        let k = self.idx.partition_point(|&i| i < len);
        Plan {
            idx: self.idx[..k].to_vec(),
            times: self.times[..k].to_vec(),
        }
    }
}

/// Replaces every value failing `ok` by the last one passing it (the first good one for a bad
/// start, `fallback` if there is none). Returns the values and how many were replaced.
fn held_finite<T: Copy>(mut v: Vec<T>, ok: impl Fn(&T) -> bool, fallback: T) -> (Vec<T>, usize) {
    let mut last = v.iter().copied().find(|x| ok(x)).unwrap_or(fallback);
    let mut replaced = 0;
    for x in v.iter_mut() {
        if ok(x) {
            last = *x;
        } else {
            *x = last;
            replaced += 1;
        }
    }
    (v, replaced)
}

/// Colours and translucency of one drawn bicycle.
struct BikeStyle {
    frame: Rgba,
    wheel: Rgba,
    rider: Rgba,
    rider_fill: FillMode,
    /// Line radius multiplier (ghosts are drawn thinner so the engine bicycle stays in front).
    thickness: f32,
    /// Whether to draw the body mass centres and steer axis (the engine only, to keep ghosts
    /// light).
    details: bool,
    label: String,
}

impl BikeStyle {
    fn engine() -> Self {
        BikeStyle {
            frame: [225, 225, 225, 255],
            wheel: [200, 200, 200, 255],
            rider: [200, 200, 210, 90],
            rider_fill: FillMode::Solid,
            thickness: 1.0,
            details: true,
            label: "engine".into(),
        }
    }

    fn ghost(model: &str) -> Self {
        let c = source_colour(model);
        BikeStyle {
            frame: with_alpha(c, 140),
            wheel: with_alpha(c, 140),
            rider: with_alpha(c, 90),
            rider_fill: FillMode::MajorWireframe,
            thickness: 0.7,
            details: false,
            label: model.to_owned(),
        }
    }
}

fn color(c: Rgba) -> Color {
    Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
}

/// Where a ghost's wheels sit on its frames: each wheel's pose relative to its frame (rear
/// wheel on the rear frame, front wheel on the front frame), taken from one pose.
#[derive(Debug, Clone, Copy, Default)]
struct GhostWheels {
    rear: Isometry3<f64>,
    front: Isometry3<f64>,
}

impl GhostWheels {
    fn of(p: &BicyclePose) -> Self {
        let rel = |frame: &Isometry3<f64>, wheel: &Isometry3<f64>| {
            let r = frame.inverse() * wheel;
            let finite = r
                .translation
                .vector
                .iter()
                .chain(r.rotation.coords.iter())
                .all(|c| c.is_finite());
            if finite {
                r
            } else {
                Isometry3::identity()
            }
        };
        GhostWheels {
            rear: rel(&p.rear_frame, &p.rear_wheel),
            front: rel(&p.front_frame, &p.front_wheel),
        }
    }
}

/// A static rigid transform (parent from child).
fn static_transform(m: &Isometry3<f64>) -> Transform3D {
    let t = m.translation.vector;
    let q = m.rotation.coords;
    Transform3D::from_translation_rotation(
        [t.x as f32, t.y as f32, t.z as f32],
        rerun::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32]),
    )
}

/// The static child shapes of each body, logged once. With `ghost_wheels` the wheels are
/// children of their frames (`rear_frame/rear_wheel`, `front_frame/front_wheel`) instead of
/// bodies of their own.
fn log_bike_shapes(
    rec: &RecordingStream,
    base: &str,
    s: &BikeShapes,
    style: &BikeStyle,
    ghost_wheels: Option<&GhostWheels>,
) -> Result<(), RecordError> {
    let tube = s.tube_radius * style.thickness;
    let strips = |strips: &[Vec<[f32; 3]>], c: Rgba, r: f32| {
        LineStrips3D::new(strips.iter().cloned())
            .with_radii([r])
            .with_colors([color(c)])
    };
    rec.log_static(
        format!("{base}/rear_frame/tubes"),
        &strips(&s.rear_frame, style.frame, tube)
            .with_labels([style.label.as_str()])
            .with_show_labels(false),
    )?;
    let e = &s.rider;
    rec.log_static(
        format!("{base}/rear_frame/rider"),
        &Ellipsoids3D::from_centers_and_half_sizes([e.centre], [e.half_sizes])
            .with_quaternions([rerun::Quaternion::from_xyzw(e.rotation_xyzw)])
            .with_colors([color(style.rider)])
            .with_fill_mode(style.rider_fill)
            .with_line_radii([0.004]),
    )?;
    rec.log_static(
        format!("{base}/front_frame/fork"),
        &strips(&s.front_frame, style.frame, tube),
    )?;
    let (rear_wheel, front_wheel) = match ghost_wheels {
        Some(w) => {
            let (rear, front) = (
                format!("{base}/rear_frame/rear_wheel"),
                format!("{base}/front_frame/front_wheel"),
            );
            rec.log_static(rear.as_str(), &static_transform(&w.rear))?;
            rec.log_static(front.as_str(), &static_transform(&w.front))?;
            (rear, front)
        }
        None => (format!("{base}/rear_wheel"), format!("{base}/front_wheel")),
    };
    rec.log_static(
        format!("{rear_wheel}/wheel"),
        &strips(&s.rear_wheel, style.wheel, tube * 1.3),
    )?;
    rec.log_static(
        format!("{front_wheel}/wheel"),
        &strips(&s.front_wheel, style.wheel, tube * 1.3),
    )?;
    if style.details {
        rec.log_static(
            format!("{base}/rear_frame/steer_axis"),
            &Arrows3D::from_vectors([s.steer_axis.1])
                .with_origins([s.steer_axis.0])
                .with_radii([tube * 0.5])
                .with_colors([Color::from_rgb(255, 90, 90)]),
        )?;
        rec.log_static(
            format!("{base}/rear_frame/body_mass_centre"),
            &Points3D::new([s.rear_body_com])
                .with_radii([0.03])
                .with_colors([Color::from_rgb(255, 160, 0)]),
        )?;
        rec.log_static(
            format!("{base}/front_frame/body_mass_centre"),
            &Points3D::new([s.front_assembly_com])
                .with_radii([0.02])
                .with_colors([Color::from_rgb(255, 160, 0)]),
        )?;
    }
    Ok(())
}

/// Time between two points of a drawn contact track, s (see [`log_contacts`]).
pub const TRACK_POINT_INTERVAL: f64 = 0.04;

/// Entity of the chase camera the 3D view looks through.
pub const CHASE_CAMERA: &str = "world/chase_camera";

/// A pinhole camera that rides behind and to the right of the engine bicycle, above the rider,
/// looking at its middle along its current heading. The 3D view tracks it, so the bicycle stays
/// framed however far it rides (tracking a body instead makes the viewer zoom to its bounds).
fn log_chase_camera(
    rec: &RecordingStream,
    plan: &Plan,
    trace: &RunTrace,
    poses: &[BicyclePose],
) -> Result<(), RecordError> {
    use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
    let w = trace.bicycle.wheelbase.abs().clamp(0.3, 5.0);
    let mut last = (Vector3::zeros(), UnitQuaternion::identity());
    let mut translations = Vec::with_capacity(poses.len());
    let mut rotations = Vec::with_capacity(poses.len());
    for p in poses {
        let hub = p.rear_frame.translation.vector;
        let fwd = p.rear_frame.rotation * Vector3::x();
        let fwd = Vector3::new(fwd.x, fwd.y, 0.0).try_normalize(1e-9);
        if let (Some(fwd), true) = (fwd, hub.iter().all(|c| c.is_finite())) {
            let right = Vector3::new(fwd.y, -fwd.x, 0.0);
            let target = hub + fwd * (0.5 * w) + Vector3::new(0.0, 0.0, 0.3);
            let eye =
                target - fwd * (2.5 * w) + right * (3.0 * w) + Vector3::new(0.0, 0.0, 1.8 * w);
            // Camera axes (rerun's default RDF: x right, y down, z forward) in the world.
            let z = (target - eye).normalize();
            let x = z.cross(&Vector3::z()).normalize();
            let y = z.cross(&x);
            let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
            last = (eye, UnitQuaternion::from_rotation_matrix(&rot));
        }
        let (eye, q) = last;
        translations.push([eye.x as f32, eye.y as f32, eye.z as f32]);
        let c = q.coords;
        rotations.push(rerun::Quaternion::from_xyzw([
            c.x as f32, c.y as f32, c.z as f32, c.w as f32,
        ]));
    }
    rec.log_static(
        CHASE_CAMERA,
        &rerun::Pinhole::from_fov_and_aspect_ratio(0.9, 1.6).with_image_plane_distance(0.05),
    )?;
    plan.send(
        rec,
        CHASE_CAMERA,
        Transform3D::update_fields()
            .with_many_translation(translations)
            .with_many_quaternion(rotations)
            .columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// One `Transform3D` column per body (the two frames only, unless `wheels`). Non-finite poses
/// are held at the last finite one (the viewer cannot draw them, and a blown-up run is exactly
/// the one worth looking at).
fn log_bike_motion(
    rec: &RecordingStream,
    plan: &Plan,
    base: &str,
    poses: &[BicyclePose],
    who: &str,
    wheels: bool,
) -> Result<Option<String>, RecordError> {
    type Body = (&'static str, fn(&BicyclePose) -> Isometry3<f64>);
    let bodies: [Body; 4] = [
        ("rear_frame", |p| p.rear_frame),
        ("front_frame", |p| p.front_frame),
        ("rear_wheel", |p| p.rear_wheel),
        ("front_wheel", |p| p.front_wheel),
    ];
    let mut worst = 0;
    for (body, get) in bodies.into_iter().take(if wheels { 4 } else { 2 }) {
        let isos: Vec<Isometry3<f64>> = poses.iter().map(get).collect();
        let ok = |m: &Isometry3<f64>| {
            m.translation
                .vector
                .iter()
                .chain(m.rotation.coords.iter())
                .all(|c| c.is_finite())
        };
        let (isos, replaced) = held_finite(isos, ok, Isometry3::identity());
        worst = worst.max(replaced);
        let translations = isos.iter().map(|m| {
            let t = m.translation.vector;
            [t.x as f32, t.y as f32, t.z as f32]
        });
        let rotations = isos.iter().map(|m| {
            let q = m.rotation.coords;
            rerun::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32])
        });
        plan.send(
            rec,
            format!("{base}/{body}"),
            Transform3D::update_fields()
                .with_many_translation(translations)
                .with_many_quaternion(rotations)
                .columns_of_unit_batches()?,
        )?;
    }
    Ok((worst > 0).then(|| {
        format!(
            "{who}: {worst} of {} poses were not finite; drawn at the last finite pose",
            poses.len()
        )
    }))
}

/// Contact points (one point per sample) and their tracks on the ground.
///
/// A track that grows with time would cost O(n^2) points if each sample carried the whole
/// path. Instead each track is two strips: `past`, re-sent every `k` samples with the path up
/// to then, and `recent`, sent every sample with the at most `k` points since the last `past`
/// update. With the path decimated to one point per [`TRACK_POINT_INTERVAL`] (every m-th
/// sample), together they draw the path so far for about (n / 2m) (k + n / k) points,
/// smallest at k = sqrt(n): n^1.5 / m, ~9 k points for a 1,001-sample run at 10 ms instead of
/// ~500 k for the whole path at every sample.
fn log_contacts(
    rec: &RecordingStream,
    plan: &Plan,
    base: &str,
    poses: &[BicyclePose],
    style: &BikeStyle,
) -> Result<(), RecordError> {
    let n = poses.len();
    if n == 0 {
        return Ok(());
    }
    // Track geometry keeps every m-th sample (one point per TRACK_POINT_INTERVAL): the
    // contact moves a few centimetres per 10 ms sample, and chords of 0.04 s deviate from
    // the path by millimetres at most on any curve a bicycle rides (L^2 / 8R: 5 mm for
    // 28 cm chords at 7 m/s on a 2 m radius). The strips then cost m times fewer points.
    let interval = if plan.times.len() > 1 {
        (plan.times[plan.times.len() - 1] - plan.times[0]) / (plan.times.len() - 1) as f64
    } else {
        TRACK_POINT_INTERVAL
    };
    let m = ((TRACK_POINT_INTERVAL / interval.max(1e-12)).round() as usize).clamp(1, 64);
    // `past` is re-sent every k samples, k near sqrt(n) and a multiple of m (see above).
    let k = ((n as f64).sqrt().ceil() as usize).max(8).div_ceil(m) * m;
    let finite = |p: &[f32; 3]| p.iter().all(|c| c.is_finite());
    for (name, shade, get) in [
        (
            "rear",
            0.75_f32,
            (|p: &BicyclePose| p.rear_contact) as fn(&BicyclePose) -> nalgebra::Point3<f64>,
        ),
        ("front", 1.0, |p| p.front_contact),
    ] {
        let pts: Vec<[f32; 3]> = poses
            .iter()
            .map(|p| {
                let c = get(p);
                // A hair above the ground slab so the track is not z-fighting with it.
                [c.x as f32, c.y as f32, c.z as f32 + 0.004]
            })
            .collect();
        let (pts, _) = held_finite(pts, finite, [0.0; 3]);
        let c = style.frame;
        let col = color([
            (f32::from(c[0]) * shade) as u8,
            (f32::from(c[1]) * shade) as u8,
            (f32::from(c[2]) * shade) as u8,
            255,
        ]);

        let contact = format!("{base}/contact/{name}");
        rec.log_static(
            contact.as_str(),
            &Points3D::update_fields()
                .with_radii([0.03])
                .with_colors([col]),
        )?;
        plan.send(
            rec,
            contact.as_str(),
            Points3D::update_fields()
                .with_positions(pts.clone())
                .columns_of_unit_batches()?,
        )?;

        let track = format!("{base}/track/{name}");
        let style_of = || {
            LineStrips3D::update_fields()
                .with_radii([0.008])
                .with_colors([col])
        };
        rec.log_static(format!("{track}/past"), &style_of())?;
        rec.log_static(format!("{track}/recent"), &style_of())?;
        // The decimated path from sample `from` (a multiple of m) to sample `to`, always
        // ending exactly at `to`, where the contact point is drawn.
        let path = |from: usize, to: usize| -> Vec<[f32; 3]> {
            let mut v: Vec<[f32; 3]> = (from..=to).step_by(m).map(|j| pts[j]).collect();
            if !to.is_multiple_of(m) {
                v.push(pts[to]);
            }
            v
        };
        // `recent`: from the last multiple of k up to each sample.
        let recent: Vec<Vec<[f32; 3]>> = (0..n).map(|i| path((i / k) * k, i)).collect();
        plan.send(
            rec,
            format!("{track}/recent"),
            LineStrips3D::new(recent).columns_of_unit_batches()?,
        )?;
        // `past`: at every multiple of k, the whole path up to it.
        let at: Vec<usize> = (0..n).step_by(k).skip(1).collect();
        if !at.is_empty() {
            let past: Vec<Vec<[f32; 3]>> = at.iter().map(|&i| path(0, i)).collect();
            let times = at.iter().map(|&i| plan.times[i]);
            rec.send_columns(
                format!("{track}/past"),
                [TimeColumn::new_duration_secs(TIMELINE, times)],
                LineStrips3D::new(past).columns_of_unit_batches()?,
            )?;
        }
    }
    Ok(())
}

/// The ground: a flat slab under everything the engine bicycle visits, with a grid so speed
/// and turning are visible, sized to the run so the default camera frames the bicycle.
fn log_ground(rec: &RecordingStream, trace: &RunTrace) -> Result<(), RecordError> {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut add = |x: f64, y: f64| {
        if x.is_finite() && y.is_finite() {
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
        }
    };
    for p in &trace.engine_poses {
        add(p.rear_contact.x, p.rear_contact.y);
        add(p.front_contact.x, p.front_contact.y);
    }
    // An analytic-only run: the first ghost's path sizes the ground.
    if trace.engine_poses.is_empty() {
        if let Some((_, g)) = trace.ghost_poses.first() {
            for p in g {
                add(p.rear_contact.x, p.rear_contact.y);
            }
        }
    }
    if !lo[0].is_finite() {
        lo = [-1.0, -1.0];
        hi = [2.0, 1.0];
    }
    // Clamp absurd extents (a diverged run) so the grid stays a few hundred lines.
    let margin = 2.0;
    let lo = lo.map(|v| (v - margin).max(-5000.0));
    let hi = hi.map(|v| (v + margin).min(5000.0));
    let spacing = nice_spacing((hi[0] - lo[0]).max(hi[1] - lo[1]));
    let lo = lo.map(|v| (v / spacing).floor() * spacing);
    let hi = hi.map(|v| (v / spacing).ceil() * spacing);
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let half = [(hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0];
    let thick = 0.01;
    rec.log_static(
        format!("{}/ground", blueprint::WORLD),
        &Boxes3D::from_centers_and_half_sizes(
            [[centre[0] as f32, centre[1] as f32, -thick]],
            [[half[0] as f32, half[1] as f32, thick]],
        )
        .with_colors([Color::from_rgb(58, 66, 58)])
        .with_fill_mode(FillMode::Solid),
    )?;
    let mut lines: Vec<Vec<[f32; 3]>> = Vec::new();
    let z = 0.001_f32;
    let mut x = lo[0];
    while x <= hi[0] + 1e-9 {
        lines.push(vec![
            [x as f32, lo[1] as f32, z],
            [x as f32, hi[1] as f32, z],
        ]);
        x += spacing;
    }
    let mut y = lo[1];
    while y <= hi[1] + 1e-9 {
        lines.push(vec![
            [lo[0] as f32, y as f32, z],
            [hi[0] as f32, y as f32, z],
        ]);
        y += spacing;
    }
    rec.log_static(
        format!("{}/ground/grid", blueprint::WORLD),
        &LineStrips3D::new(lines)
            .with_radii([0.004])
            .with_colors([Color::from_rgb(95, 105, 95)]),
    )?;
    Ok(())
}

/// 1, 2 or 5 times a power of ten, so that `extent` has at most ~60 grid lines.
fn nice_spacing(extent: f64) -> f64 {
    let raw = (extent / 60.0).max(1.0);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

/// One plot series: its style (static, in `colour`) and its values (one column over the
/// samples).
fn log_series(
    rec: &RecordingStream,
    plan: &Plan,
    trace: &RunTrace,
    s: &PlotSeries,
    colour: [u8; 3],
) -> Result<(), RecordError> {
    // A series may end early (its model stopped), never outrun the grid.
    if s.values.len() > trace.time.len() {
        return Err(RecordError::LengthMismatch {
            what: format!("plot series {}", s.path),
            expected: trace.time.len(),
            got: s.values.len(),
        });
    }
    let path = entity_path(&s.path)?;
    rec.log_static(
        path.clone(),
        &SeriesLines::new()
            .with_names([series_name(s)])
            .with_colors([Color::from_rgb(colour[0], colour[1], colour[2])]),
    )?;
    // NaN stays NaN: the viewer draws it as a gap, which is what "undefined" should look like.
    let plan = plan.prefix(s.values.len());
    let values = plan.idx.iter().map(|&i| s.values[i]);
    plan.send(rec, path, Scalars::new(values).columns_of_unit_batches()?)?;
    Ok(())
}

/// Legend name of a series: the source, plus what the path says beyond it, plus the unit:
/// `plot/roll/engine` -> `engine [rad]`, `plot/error/huang/roll` -> `huang roll [rad]`.
pub fn series_name(s: &PlotSeries) -> String {
    let parts: Vec<&str> = s.path.trim_start_matches('/').split('/').collect();
    let tail: Vec<&str> = parts
        .iter()
        .skip(if parts.first() == Some(&"plot") { 2 } else { 0 })
        .copied()
        .filter(|p| *p != s.source)
        .collect();
    let mut name = s.source.clone();
    if !tail.is_empty() {
        if !name.is_empty() {
            name.push(' ');
        }
        name.push_str(&tail.join(" "));
    }
    if !s.unit.is_empty() {
        name.push_str(&format!(" [{}]", s.unit));
    }
    name
}

/// The scene, settings and summary as documents (static: they hold for the whole run).
fn log_documents(rec: &RecordingStream, trace: &RunTrace) -> Result<(), RecordError> {
    let doc = |name: &str, text: &str| -> Result<(), RecordError> {
        rec.log_static(
            format!("{}/{name}", blueprint::DOC),
            &TextDocument::new(text).with_media_type(MediaType::plain_text()),
        )?;
        Ok(())
    };
    doc(
        "scene",
        &format!("Scene: {}\n\n{}", trace.scene_name, trace.scene_text),
    )?;
    doc("settings", &trace.settings_text)?;
    doc("summary", &trace.summary)?;
    Ok(())
}

/// The text log: scene and settings at the start, events at their times, summary at the end.
fn log_text(rec: &RecordingStream, trace: &RunTrace, plan: &Plan) -> Result<(), RecordError> {
    let t0 = plan.times.first().copied().unwrap_or(0.0);
    let t1 = plan.times.last().copied().unwrap_or(t0);
    let mut rows: Vec<(f64, String, String)> = vec![
        (
            t0,
            "INFO".into(),
            format!("scene {}\n{}", trace.scene_name, trace.scene_text),
        ),
        (
            t0,
            "INFO".into(),
            format!("settings\n{}", trace.settings_text),
        ),
    ];
    for e in &trace.events {
        let level = match e.level.to_ascii_lowercase().as_str() {
            "info" => "INFO".to_owned(),
            "warn" | "warning" => "WARN".to_owned(),
            "error" => "ERROR".to_owned(),
            "debug" => "DEBUG".to_owned(),
            other => other.to_ascii_uppercase(),
        };
        let t = if e.time.is_finite() { e.time } else { t0 };
        rows.push((t, level, e.text.clone()));
    }
    rows.push((t1, "INFO".into(), format!("summary\n{}", trace.summary)));
    let times = rows.iter().map(|r| r.0);
    rec.send_columns(
        blueprint::LOG,
        [TimeColumn::new_duration_secs(TIMELINE, times)],
        TextLog::update_fields()
            .with_many_level(rows.iter().map(|r| r.1.clone()))
            .with_many_text(rows.iter().map(|r| r.2.clone()))
            .columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// Rows of one entity in a decoded recording.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EntityRows {
    /// Rows on a timeline.
    pub temporal: usize,
    /// Static rows (styles, shapes, documents).
    pub static_rows: usize,
}

/// What a decoded `.rrd` holds (recording store only; the blueprint is counted apart).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RrdContents {
    /// Rows per entity path, rerun's spelling (`/plot/roll/engine`).
    pub entities: BTreeMap<String, EntityRows>,
    /// Timelines seen (`sim_time`, `log_time`, ...).
    pub timelines: BTreeSet<String>,
    /// Messages of blueprint stores.
    pub blueprint_messages: usize,
    /// Whether the decoder found an RRD footer (manifest) at the end of the stream.
    pub has_footer: bool,
}

/// Decodes an `.rrd` with rerun's own decoder and counts rows per entity.
pub fn read_rrd(path: &Path) -> Result<RrdContents, RecordError> {
    let decode = |reason: String| RecordError::Decode {
        path: path.to_owned(),
        reason,
    };
    let file = File::open(path).map_err(|source| RecordError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut it = DecoderApp::decode_eager(std::io::BufReader::new(file))
        .map_err(|e| decode(e.to_string()))?;
    let mut out = RrdContents::default();
    for msg in &mut it {
        let msg = msg.map_err(|e| decode(e.to_string()))?;
        let is_blueprint = msg.store_id().kind() == rerun::StoreKind::Blueprint;
        if is_blueprint {
            out.blueprint_messages += 1;
            continue;
        }
        if let LogMsg::ArrowMsg(_, arrow) = &msg {
            let chunk = Chunk::from_arrow_msg(arrow).map_err(|e| decode(e.to_string()))?;
            let rows = out
                .entities
                .entry(chunk.entity_path().to_string())
                .or_default();
            if chunk.is_static() {
                rows.static_rows += chunk.num_rows();
            } else {
                rows.temporal += chunk.num_rows();
            }
            out.timelines
                .extend(chunk.timelines().keys().map(|t| t.to_string()));
        }
    }
    out.has_footer = !it
        .rrd_manifests()
        .map_err(|e| decode(e.to_string()))?
        .is_empty();
    Ok(out)
}

/// Every value of `component` logged to `entity` (rerun's spelling, `/plane/huang/cases`) in
/// an `.rrd`, decoded with rerun's own decoder, in the order logged (recording store only).
pub fn read_component<C: rerun::Component>(
    path: &Path,
    entity: &str,
    component: rerun::ComponentIdentifier,
) -> Result<Vec<C>, RecordError> {
    let decode = |reason: String| RecordError::Decode {
        path: path.to_owned(),
        reason,
    };
    let file = File::open(path).map_err(|source| RecordError::Io {
        path: path.to_owned(),
        source,
    })?;
    let it = DecoderApp::decode_eager(std::io::BufReader::new(file))
        .map_err(|e| decode(e.to_string()))?;
    let mut out = Vec::new();
    for msg in it {
        let msg = msg.map_err(|e| decode(e.to_string()))?;
        if msg.store_id().kind() == rerun::StoreKind::Blueprint {
            continue;
        }
        if let LogMsg::ArrowMsg(_, arrow) = &msg {
            let chunk = Chunk::from_arrow_msg(arrow).map_err(|e| decode(e.to_string()))?;
            if chunk.entity_path().to_string() == entity {
                for row in chunk.iter_component::<C>(component) {
                    out.extend(row.iter().cloned());
                }
            }
        }
    }
    Ok(out)
}

/// Rows (temporal plus static) per entity path of an `.rrd`, decoded with rerun's own decoder
/// (`re_log_encoding`, through the `rrd` feature). Paths are spelled as rerun prints them,
/// with a leading `/`.
pub fn entity_row_counts(path: &Path) -> Result<BTreeMap<String, usize>, RecordError> {
    Ok(read_rrd(path)?
        .entities
        .into_iter()
        .map(|(k, v)| (k, v.temporal + v.static_rows))
        .collect())
}

/// Whether the file ends with a valid RRD stream footer pointing inside the file (what
/// `rerun rrd verify` needs; a stream that was never closed has none).
pub fn has_valid_footer(path: &Path) -> Result<bool, RecordError> {
    let io = |source| RecordError::Io {
        path: path.to_owned(),
        source,
    };
    let mut f = File::open(path).map_err(io)?;
    let len = f.metadata().map_err(io)?.len();
    let n = StreamFooter::ENCODED_SIZE_BYTES as u64;
    if len < n {
        return Ok(false);
    }
    f.seek(SeekFrom::Start(len - n)).map_err(io)?;
    let mut buf = vec![0u8; StreamFooter::ENCODED_SIZE_BYTES];
    f.read_exact(&mut buf).map_err(io)?;
    Ok(match StreamFooter::from_rrd_bytes(&buf) {
        Ok(footer) => {
            !footer.entries.is_empty()
                && footer.entries.iter().all(|e| {
                    let s = e.rrd_footer_byte_span_from_start_excluding_header;
                    s.start.checked_add(s.len).is_some_and(|end| end <= len)
                })
        }
        Err(_) => false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("bikecheck-record-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn files_in(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn an_aborted_file_is_removed_and_a_committed_one_is_whole() {
        let d = temp_dir("abort");
        let target = d.join("out.rrd");
        let log = |p: &PendingFile| {
            p.stream()
                .unwrap()
                .log_static("x", &Points3D::new([[0.0, 0.0, 0.0]]))
                .unwrap();
        };
        // Abort: nothing left at all.
        let p = PendingFile::create(&target, RecordingStreamBuilder::new("test")).unwrap();
        log(&p);
        drop(p);
        assert_eq!(files_in(&d), Vec::<String>::new());
        // Commit: only the target, with a footer.
        let p = PendingFile::create(&target, RecordingStreamBuilder::new("test")).unwrap();
        log(&p);
        let bytes = p.commit().unwrap();
        assert_eq!(files_in(&d), vec!["out.rrd".to_owned()]);
        assert!(bytes > 0 && has_valid_footer(&target).unwrap());
        assert_eq!(bytes, std::fs::metadata(&target).unwrap().len());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_full_device_fails_at_once_naming_the_file() {
        // Rerun's own file sink hung here (its writer thread died, the flush waited forever):
        // run it on a thread so a regression fails the test instead of hanging it.
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let p =
                PendingFile::create(Path::new("/dev/full"), RecordingStreamBuilder::new("test"))
                    .unwrap();
            for i in 0..200 {
                p.stream()
                    .unwrap()
                    .log_static(
                        format!("x{i}"),
                        &Points3D::new(vec![[i as f64, 0.0, 0.0]; 500]),
                    )
                    .unwrap();
            }
            let _ = tx.send(p.commit().unwrap_err().to_string());
        });
        let e = rx
            .recv_timeout(Duration::from_secs(120))
            .expect("the recording to a full device did not end");
        assert!(
            e.contains("/dev/full") && e.contains("no space left on device"),
            "{e}"
        );
    }

    #[test]
    fn a_panic_while_recording_leaves_no_file() {
        let d = temp_dir("panic");
        let target = d.join("out.rrd");
        let t2 = target.clone();
        let r = std::panic::catch_unwind(move || {
            let p = PendingFile::create(&t2, RecordingStreamBuilder::new("test")).unwrap();
            p.stream()
                .unwrap()
                .log_static("x", &Points3D::new([[0.0, 0.0, 0.0]]))
                .unwrap();
            panic!("boom");
        });
        assert!(r.is_err());
        assert_eq!(files_in(&d), Vec::<String>::new());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn held_finite_repairs_gaps() {
        let ok = |x: &f64| x.is_finite();
        assert_eq!(
            held_finite(vec![f64::NAN, 1.0, f64::INFINITY, 3.0], ok, 0.0),
            (vec![1.0, 1.0, 1.0, 3.0], 2)
        );
        assert_eq!(held_finite(vec![f64::NAN], ok, 7.0), (vec![7.0], 1));
    }

    #[test]
    fn connect_urls() {
        assert_eq!(connect_url(""), rerun::DEFAULT_CONNECT_URL);
        assert_eq!(
            connect_url("10.0.0.2:9876"),
            "rerun+http://10.0.0.2:9876/proxy"
        );
        assert_eq!(
            connect_url("rerun+http://h:1/proxy"),
            "rerun+http://h:1/proxy"
        );
    }

    #[test]
    fn series_names() {
        let s = |path: &str, source: &str| PlotSeries {
            path: path.into(),
            source: source.into(),
            unit: "rad".into(),
            values: vec![],
        };
        assert_eq!(
            series_name(&s("plot/roll/engine", "engine")),
            "engine [rad]"
        );
        assert_eq!(
            series_name(&s("plot/error/huang/roll", "huang")),
            "huang roll [rad]"
        );
        assert_eq!(
            series_name(&s("plot/residual/eq17", "huang")),
            "huang eq17 [rad]"
        );
    }

    #[test]
    fn nice_grid_spacing() {
        assert_eq!(nice_spacing(20.0), 1.0);
        assert_eq!(nice_spacing(100.0), 2.0);
        assert_eq!(nice_spacing(250.0), 5.0);
        assert_eq!(nice_spacing(1000.0), 20.0);
    }
}
