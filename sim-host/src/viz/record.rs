//! Recordings for robotics viewers: an episode as an MCAP file (the
//! `mcap` crate, Foxglove's) with Foxglove's well-known schemas in JSON
//! encoding, so that Foxglove opens it with no plugin (`episode --record`,
//! `replay --record`).
//!
//! Topics (frame `map`: the ROS map's frame, `World::map_origin` added back
//! to the search grid's metres; step `k` at `k · 0.25 s`, the nominal time
//! of a primitive):
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/map` | `foxglove.Grid` | occupancy, once: `UINT8` 0 free, 100 occupied, 255 unknown |
//! | `/<method>/belief/target` | `foxglove.Grid` | target-class posterior mean per cell (`FLOAT32`, 0 off the candidates), every `N` steps |
//! | `/<method>/belief/entropy` | `foxglove.Grid` | normalised entropy per cell (`FLOAT32`), every `N` steps |
//! | `/<method>/robot/pose` | `foxglove.PoseInFrame` | the robot's pose, every step |
//! | `/<method>/robot/trajectory` | `foxglove.PosesInFrame` | every pose so far, every `max(N, 10)` steps |
//! | `/<method>/detections` | `foxglove.PosesInFrame` | this frame's detections at the cells they fuse into, every step |
//! | `/<method>/goal` | `foxglove.PoseInFrame` | the current goal centroid, every step while there is one |
//!
//! Each "every" topic also has a message at the start and the last step.
//! `N` is [`Rate::grid_every`] (`--record-every`, default
//! [`DEFAULT_GRID_EVERY`]): a belief grid is a few bytes per cell and the
//! trajectory grows with the episode, so writing them every step made one
//! PCSS episode on the 180 x 196-cell willow_full map 2.7 GB. Chunks are
//! zstd-compressed (the grids are mostly zeros off the candidates).
//!
//! The schemas are JSON Schemas with the field names and types of
//! Foxglove's published definitions (github.com/foxglove/schemas), written
//! here for the fields these messages use.

use crate::episode::Episode;
use crate::world::World;
use base64::Engine;
use objsearch_core::perception::observation::locate;
use objsearch_core::{CellState, Pose};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

/// Nanoseconds between steps.
pub const STEP_NS: u64 = 250_000_000;
/// Fewest steps between trajectory messages (and the last step).
pub const TRAJECTORY_EVERY: usize = 10;
/// Steps between belief-grid messages by default.
pub const DEFAULT_GRID_EVERY: usize = 10;
/// Most steps between belief-grid messages (`--record-every`).
pub const MAX_GRID_EVERY: usize = 100_000;

/// How often the large messages are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rate {
    /// Steps between belief-grid messages (1 to [`MAX_GRID_EVERY`]).
    pub grid_every: usize,
}

impl Default for Rate {
    fn default() -> Self {
        Self {
            grid_every: DEFAULT_GRID_EVERY,
        }
    }
}

impl Rate {
    /// Steps between trajectory messages: the grids' rate, at least
    /// [`TRAJECTORY_EVERY`].
    pub fn trajectory_every(&self) -> usize {
        self.grid_every.max(TRAJECTORY_EVERY)
    }
}
/// The frame every message is in.
pub const FRAME: &str = "map";

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed.
    #[error("{}: MCAP: {reason}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The writer's reason.
        reason: String,
    },
}

/// The channels of one method.
#[derive(Clone, Copy, Debug)]
pub struct MethodChannels {
    target: u16,
    entropy: u16,
    pose: u16,
    trajectory: u16,
    detections: u16,
    goal: u16,
}

/// An MCAP file being written into `W` (a claimed output's
/// [`crate::io::output::Pending`] in the CLI: nothing is at the path until
/// the finished file is committed).
pub struct Recording<W: Write + Seek> {
    writer: mcap::Writer<W>,
    path: PathBuf,
    grid: u16,
    pose_in_frame: u16,
    poses_in_frame: u16,
    sequence: u32,
    rate: Rate,
    /// The search grid's frame in the map's (`World::map_origin`).
    offset: [f64; 2],
}

impl<W: Write + Seek> Recording<W> {
    /// A recording into `w` (named `path` in errors), starting with the map;
    /// the grids and trajectory at `rate`.
    pub fn new(w: W, path: &Path, world: &World, rate: Rate) -> Result<Self, RecordError> {
        let err = mcap_err(path);
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .profile("")
            .create(w)
            .map_err(&err)?;
        let grid = writer
            .add_schema("foxglove.Grid", "jsonschema", grid_schema().as_bytes())
            .map_err(&err)?;
        let pose_in_frame = writer
            .add_schema(
                "foxglove.PoseInFrame",
                "jsonschema",
                pose_in_frame_schema().as_bytes(),
            )
            .map_err(&err)?;
        let poses_in_frame = writer
            .add_schema(
                "foxglove.PosesInFrame",
                "jsonschema",
                poses_in_frame_schema().as_bytes(),
            )
            .map_err(&err)?;
        let map = writer
            .add_channel(grid, "/map", "json", &BTreeMap::new())
            .map_err(&err)?;
        let mut r = Self {
            writer,
            path: path.to_path_buf(),
            grid,
            pose_in_frame,
            poses_in_frame,
            sequence: 0,
            rate: Rate {
                grid_every: rate.grid_every.clamp(1, MAX_GRID_EVERY),
            },
            offset: world.map_origin,
        };
        let g = &world.grid;
        let cells: Vec<u8> = (0..g.len())
            .map(|c| match g.state(c) {
                CellState::Free => 0,
                CellState::Occupied => 100,
                CellState::Unknown => 255,
            })
            .collect();
        let msg = grid_message(world, r.offset, 0, "occupancy", 1, 1, &cells);
        r.write(map, 0, &msg)?;
        Ok(r)
    }

    /// The channels of `method` (topics under `/<method>/`).
    pub fn method(&mut self, method: &str) -> Result<MethodChannels, RecordError> {
        let err = mcap_err(&self.path);
        let mut add = |topic: &str, schema: u16| {
            self.writer
                .add_channel(
                    schema,
                    &format!("/{method}/{topic}"),
                    "json",
                    &BTreeMap::new(),
                )
                .map_err(&err)
        };
        Ok(MethodChannels {
            target: add("belief/target", self.grid)?,
            entropy: add("belief/entropy", self.grid)?,
            pose: add("robot/pose", self.pose_in_frame)?,
            trajectory: add("robot/trajectory", self.poses_in_frame)?,
            detections: add("detections", self.poses_in_frame)?,
            goal: add("goal", self.pose_in_frame)?,
        })
    }

    /// The episode's state after `step` frames (`last`: the episode ended).
    pub fn step(
        &mut self,
        ch: &MethodChannels,
        ep: &Episode,
        step: usize,
        last: bool,
    ) -> Result<(), RecordError> {
        let t = (step as u64).saturating_mul(STEP_NS);
        if step.is_multiple_of(self.rate.grid_every) || last {
            self.grids(ch, ep, t)?;
        }
        let off = self.offset;
        self.write(ch.pose, t, &pose_in_frame(t, &ep.pose, off))?;
        if step.is_multiple_of(self.rate.trajectory_every()) || last {
            let traj = poses_in_frame(t, ep.trajectory.iter().copied(), off);
            self.write(ch.trajectory, t, &traj)?;
        }
        let g = ep.world.grid.view();
        let cells: Vec<Pose> = ep
            .last_frame
            .iter()
            .filter_map(|d| locate(g, &ep.search.perception, &ep.pose, &d.detection).ok())
            .map(|c| cell_pose(&ep.world, c))
            .collect();
        self.write(ch.detections, t, &poses_in_frame(t, cells.into_iter(), off))?;
        if let Some(goal) = ep.brain.searcher.goal() {
            let p = cell_pose(&ep.world, goal.cell.index());
            self.write(ch.goal, t, &pose_in_frame(t, &p, off))?;
        }
        Ok(())
    }

    /// The belief grids (target posterior, entropy) at time `t`.
    fn grids(&mut self, ch: &MethodChannels, ep: &Episode, t: u64) -> Result<(), RecordError> {
        let s = &ep.brain.searcher;
        let mut v = vec![0.0f32; s.grid().len()];
        s.belief().posterior_map(s.target_index(), &mut v);
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.write(
            ch.target,
            t,
            &grid_message(&ep.world, self.offset, t, "posterior", 7, 4, &bytes),
        )?;
        s.belief().entropy_map(&mut v);
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.write(
            ch.entropy,
            t,
            &grid_message(&ep.world, self.offset, t, "entropy", 7, 4, &bytes),
        )
    }

    /// Run `ep` to its end, recording every step under `method`'s topics;
    /// returns the frames advanced.
    pub fn run(&mut self, method: &str, ep: &mut Episode) -> Result<usize, RecordError> {
        let ch = self.method(method)?;
        let mut step = 0;
        self.step(&ch, ep, 0, ep.is_done())?;
        while ep.advance().is_some() {
            step += 1;
            self.step(&ch, ep, step, ep.is_done())?;
        }
        Ok(step)
    }

    /// Write the summary (the chunk and message indexes a viewer seeks by);
    /// returns the output to be committed.
    pub fn finish(mut self) -> Result<W, RecordError> {
        self.writer.finish().map_err(mcap_err(&self.path))?;
        Ok(self.writer.into_inner())
    }

    fn write(&mut self, channel: u16, t: u64, msg: &Value) -> Result<(), RecordError> {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: t,
            publish_time: t,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let data = serde_json::to_vec(msg).map_err(|e| RecordError::Mcap {
            path: self.path.clone(),
            reason: e.to_string(),
        })?;
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(mcap_err(&self.path))
    }
}

fn mcap_err(path: &Path) -> impl Fn(mcap::McapError) -> RecordError + '_ {
    move |e| RecordError::Mcap {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

fn time(t: u64) -> Value {
    json!({ "sec": t / 1_000_000_000, "nsec": t % 1_000_000_000 })
}

/// A pose in the x-y plane of the search grid as Foxglove's position +
/// quaternion (yaw about z), moved by `off` into the map's frame.
fn pose(p: &Pose, off: [f64; 2]) -> Value {
    let h = p.yaw as f64 / 2.0;
    json!({
        "position": { "x": p.x as f64 + off[0], "y": p.y as f64 + off[1], "z": 0.0 },
        "orientation": { "x": 0.0, "y": 0.0, "z": h.sin(), "w": h.cos() },
    })
}

/// The centre of `cell`, heading 0.
fn cell_pose(world: &World, cell: usize) -> Pose {
    let (x, y) = world.grid.center(cell);
    Pose { x, y, yaw: 0.0 }
}

fn pose_in_frame(t: u64, p: &Pose, off: [f64; 2]) -> Value {
    json!({ "timestamp": time(t), "frame_id": FRAME, "pose": pose(p, off) })
}

fn poses_in_frame(t: u64, ps: impl Iterator<Item = Pose>, off: [f64; 2]) -> Value {
    let poses: Vec<Value> = ps.map(|p| pose(&p, off)).collect();
    json!({ "timestamp": time(t), "frame_id": FRAME, "poses": poses })
}

/// A `foxglove.Grid` of the world's cells, one field of numeric type `ty`
/// (`size` bytes per cell), row-major from the grid's origin.
fn grid_message(
    world: &World,
    off: [f64; 2],
    t: u64,
    field: &str,
    ty: u8,
    size: u32,
    data: &[u8],
) -> Value {
    let g = &world.grid;
    let (ox, oy) = g.origin();
    let res = g.resolution();
    json!({
        "timestamp": time(t),
        "frame_id": FRAME,
        "pose": pose(&Pose { x: ox, y: oy, yaw: 0.0 }, off),
        "column_count": g.width(),
        "cell_size": { "x": res, "y": res },
        "row_stride": g.width() as u32 * size,
        "cell_stride": size,
        "fields": [{ "name": field, "offset": 0, "type": ty }],
        "data": base64::engine::general_purpose::STANDARD.encode(data),
    })
}

fn time_schema() -> Value {
    json!({ "type": "object", "title": "time", "properties": {
        "sec": { "type": "integer", "minimum": 0 },
        "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 } } })
}

fn pose_schema() -> Value {
    let num = json!({ "type": "number" });
    json!({ "type": "object", "title": "foxglove.Pose", "properties": {
        "position": { "type": "object", "title": "foxglove.Vector3",
            "properties": { "x": num, "y": num, "z": num } },
        "orientation": { "type": "object", "title": "foxglove.Quaternion",
            "properties": { "x": num, "y": num, "z": num, "w": num } } } })
}

fn grid_schema() -> String {
    let num = json!({ "type": "number" });
    let uint = json!({ "type": "integer", "minimum": 0 });
    json!({
        "title": "foxglove.Grid", "description": "A 2D grid of data", "type": "object",
        "properties": {
            "timestamp": time_schema(),
            "frame_id": { "type": "string" },
            "pose": pose_schema(),
            "column_count": uint,
            "cell_size": { "type": "object", "title": "foxglove.Vector2",
                "properties": { "x": num, "y": num } },
            "row_stride": uint,
            "cell_stride": uint,
            "fields": { "type": "array", "items": {
                "type": "object", "title": "foxglove.PackedElementField",
                "properties": {
                    "name": { "type": "string" },
                    "offset": uint,
                    "type": { "title": "foxglove.NumericType", "type": "integer",
                        "description": "0 UNKNOWN, 1 UINT8, 2 INT8, 3 UINT16, 4 INT16, 5 UINT32, 6 INT32, 7 FLOAT32, 8 FLOAT64" } } } },
            "data": { "type": "string", "contentEncoding": "base64" }
        }
    })
    .to_string()
}

fn pose_in_frame_schema() -> String {
    json!({ "title": "foxglove.PoseInFrame", "type": "object", "properties": {
        "timestamp": time_schema(), "frame_id": { "type": "string" }, "pose": pose_schema() } })
    .to_string()
}

fn poses_in_frame_schema() -> String {
    json!({ "title": "foxglove.PosesInFrame", "type": "object", "properties": {
        "timestamp": time_schema(), "frame_id": { "type": "string" },
        "poses": { "type": "array", "items": pose_schema() } } })
    .to_string()
}
