//! Per-frame result sinks: one trait, one type per output format (DESIGN.md §6).
//!
//! A sink receives every [`FrameResult`] in order and, at the end, the run's summary; it writes
//! through an [`AtomicFile`], so a run that fails or is interrupted before `finish` leaves
//! nothing under the final name. To add a format: a type here (or in a new file beside this one)
//! implementing [`ResultSink`], and one line in the run's sink table (`run::open_sinks`).

use crate::io::output::AtomicFile;
use crate::track::result::FrameResult;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The run's summary, serialisable without naming its type here (it is the run loop's).
pub trait Summary {
    fn write_json(&self, w: &mut dyn Write) -> io::Result<()>;
}

impl<T: serde::Serialize> Summary for T {
    fn write_json(&self, w: &mut dyn Write) -> io::Result<()> {
        serde_json::to_writer_pretty(w, self)?;
        Ok(())
    }
}

/// Where per-frame results go.
pub trait ResultSink: Send {
    /// The file written (named in errors).
    fn path(&self) -> &Path;
    /// One processed frame.
    fn write(&mut self, r: &FrameResult) -> io::Result<()>;
    /// The same frame's result for vehicle `id` (2, 3, …) when several are tracked at once,
    /// after [`Self::write`]'s: a format that holds several objects (MOT) writes it; the others
    /// (one vehicle per file) leave it to that vehicle's own file.
    fn write_other(&mut self, _r: &FrameResult, _id: usize) -> io::Result<()> {
        Ok(())
    }
    /// Every frame was written: complete the output and move it into place.
    fn finish(self: Box<Self>, summary: &dyn Summary) -> io::Result<()>;
}

/// The per-frame CSV header of DESIGN.md §6 — a contract: never reorder or rename these.
pub const CSV_HEADER: [&str; 20] = [
    "frame", "time_s", "status", "det_x", "det_y", "det_w", "det_h", "est_x", "est_y", "est_vx", "est_vy", "box_x",
    "box_y", "box_w", "box_h", "ell_cx", "ell_cy", "ell_sxx", "ell_sxy", "ell_syy",
];

/// Columns appended with `--csv-extra`: the accepted detection's score, the camera's motion
/// since the previous frame (image px), and the premise check of the frame's chosen detection
/// (`verified` or its failed checks joined by `+`, the memory's scores near and at it, its peak's
/// offset, the box's colour distance from the first frame's; empty when none was judged), the
/// half-widths of the strips the update applied (scene px; empty when none was), the size
/// doubt after the frame (empty without an active track), where the anchor placed the
/// target when it disputed a verified detection and the strip took that place in (image px
/// from the detection's centre; empty otherwise), and which stage measured the camera's motion
/// (`fine`, `coarse` or `held`: [`crate::geometry::MotionStage`]) and the fine stage's own bound
/// on its error at the target (px; 0 when not measured: [`crate::geometry::CameraMotion::bound_px`]),
/// then the anchor's own match around the chosen detection whether or not it was the evidence
/// (its best score in the window, its score at the detection, its peak's offset from the
/// detection's centre in image px; empty when none: [`crate::track::result::AnchorMatch`]),
/// then what moves around it on the camera-compensated frames (the peak box average of the
/// difference within a box and a half of it, that at the detection, the window's floor, in grey levels,
/// and the peak's offset in image px; empty when not measured: [`crate::track::result::MotionMatch`]),
/// then the half-width of the strip across the target's travel the drawn set was also cut by
/// (scene px; empty when it was not: `tracking.across_track_share`).
pub const CSV_EXTRA: [&str; 28] = [
    "det_score",
    "cam_dx",
    "cam_dy",
    "cam_roll_deg",
    "premise",
    "mem_score",
    "mem_score_at",
    "mem_dx",
    "mem_dy",
    "colour_dist",
    "strip_x",
    "strip_y",
    "size_doubt",
    "anchor_dx",
    "anchor_dy",
    "cam_stage",
    "cam_bound_px",
    "anchor_score",
    "anchor_score_at",
    "anchor_peak_dx",
    "anchor_peak_dy",
    "motion_peak",
    "motion_at",
    "motion_floor",
    "motion_dx",
    "motion_dy",
    "strip_across",
    "colour_beside",
];

/// Columns appended with `[world] homography`, after every other (m, m/s, m²): the world
/// position set's centre, the velocity through the map's derivative there, and the set's shape
/// (its exact image on the ground plane: [`crate::track::result::WorldEstimate`]); empty on a
/// row without an estimate, or whose set reaches the map's vanishing line.
pub const CSV_WORLD: [&str; 7] = ["world_x", "world_y", "world_vx", "world_vy", "world_sxx", "world_sxy", "world_syy"];

/// Columns appended with `[output] lookahead_s`, after the world columns (image px of the row's
/// frame): where the target can be that long after the frame, as if the camera held still
/// ([`crate::track::result::Lookahead`]: the centre and shape of `in_last_image`); empty without
/// a track. Claimed, as the row's own set is, only where the row's status vouches.
pub const CSV_AHEAD: [&str; 5] = ["ahead_cx", "ahead_cy", "ahead_sxx", "ahead_sxy", "ahead_syy"];

/// Which columns the per-frame CSV appends to the contract's.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CsvColumns {
    /// [`CSV_EXTRA`] (`--csv-extra`).
    pub extra: bool,
    /// [`CSV_WORLD`] (`[world] homography`), after the extra columns.
    pub world: bool,
    /// [`CSV_AHEAD`] (`[output] lookahead_s`), after the world columns.
    pub lookahead: bool,
}

/// Writes the per-frame CSV, one row per input frame, atomically.
pub struct CsvSink {
    path: PathBuf,
    inner: csv::Writer<AtomicFile>,
    columns: CsvColumns,
}

fn num(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        String::new()
    }
}

/// `v` as the per-frame CSV holds it: written with `decimals` decimals and read back (None where
/// the CSV leaves the cell empty: a value that is not finite). What is computed from a run's
/// results while it tracks (`eval::row_from_result`) is then `eval`'s on the written CSV, to
/// the last digit.
pub fn as_written(v: f64, decimals: usize) -> Option<f64> {
    num(v, decimals).parse().ok()
}

impl CsvSink {
    /// The contract's columns, then those `columns` asks for ([`CSV_EXTRA`], [`CSV_WORLD`],
    /// [`CSV_AHEAD`]).
    pub fn create(path: &Path, columns: CsvColumns) -> io::Result<CsvSink> {
        let mut inner = csv::Writer::from_writer(AtomicFile::create(path)?);
        let extra: &[&str] = if columns.extra { &CSV_EXTRA } else { &[] };
        let world: &[&str] = if columns.world { &CSV_WORLD } else { &[] };
        let ahead: &[&str] = if columns.lookahead { &CSV_AHEAD } else { &[] };
        inner.write_record(CSV_HEADER.iter().chain(extra).chain(world).chain(ahead))?;
        Ok(CsvSink { path: path.to_path_buf(), inner, columns })
    }
}

impl ResultSink for CsvSink {
    fn path(&self) -> &Path {
        &self.path
    }

    fn write(&mut self, r: &FrameResult) -> io::Result<()> {
        let mut rec: Vec<String> = Vec::with_capacity(CSV_HEADER.len());
        rec.push((r.index + 1).to_string());
        rec.push(num(r.time_s, 4));
        rec.push(r.status.as_str().to_string());
        match &r.detection {
            Some(d) => rec.extend([d.x, d.y, d.w, d.h].map(|v| num(v, 2))),
            None => rec.extend(std::iter::repeat_n(String::new(), 4)),
        }
        match &r.estimate {
            Some(e) => {
                rec.extend(
                    [e.centre_in_image.x, e.centre_in_image.y, e.velocity_scene.x, e.velocity_scene.y]
                        .map(|v| num(v, 3)),
                );
                rec.extend([e.bbox.x, e.bbox.y, e.bbox.w, e.bbox.h].map(|v| num(v, 2)));
                let el = &e.ellipse_in_image;
                rec.extend([el.centre.x, el.centre.y].map(|v| num(v, 3)));
                rec.extend([el.shape[(0, 0)], el.shape[(0, 1)], el.shape[(1, 1)]].map(|v| num(v, 4)));
            }
            None => rec.extend(std::iter::repeat_n(String::new(), 13)),
        }
        if self.columns.extra {
            rec.push(r.detection_score.map(|v| num(v, 4)).unwrap_or_default());
            rec.push(num(r.camera.image_from_prev.t.x, 3));
            rec.push(num(r.camera.image_from_prev.t.y, 3));
            rec.push(num(r.camera.roll_rad.to_degrees(), 4));
            let p = r.premise.as_ref();
            rec.push(p.map(|p| p.summary()).unwrap_or_default());
            let opt = |v: Option<f64>, d: usize| v.map(|v| num(v, d)).unwrap_or_default();
            rec.push(opt(p.and_then(|p| p.score), 4));
            rec.push(opt(p.and_then(|p| p.score_at_detection), 4));
            rec.push(opt(p.and_then(|p| p.offset.map(|o| o.x)), 2));
            rec.push(opt(p.and_then(|p| p.offset.map(|o| o.y)), 2));
            rec.push(opt(p.and_then(|p| p.colour_distance), 4));
            rec.push(opt(r.strip.map(|s| s.x), 3));
            rec.push(opt(r.strip.map(|s| s.y), 3));
            rec.push(opt(r.size_doubt, 4));
            rec.push(opt(p.and_then(|p| p.anchor_dispute.map(|a| a.x)), 2));
            rec.push(opt(p.and_then(|p| p.anchor_dispute.map(|a| a.y)), 2));
            rec.push(r.camera.stage.as_str().to_string());
            rec.push(num(r.camera.bound_px, 3));
            let anchor = p.and_then(|p| p.anchor);
            rec.push(opt(anchor.map(|a| a.score), 4));
            rec.push(opt(anchor.map(|a| a.score_at_detection), 4));
            rec.push(opt(anchor.map(|a| a.offset.x), 2));
            rec.push(opt(anchor.map(|a| a.offset.y), 2));
            let motion = p.and_then(|p| p.motion);
            rec.push(opt(motion.map(|m| m.peak), 3));
            rec.push(opt(motion.map(|m| m.at_detection), 3));
            rec.push(opt(motion.map(|m| m.floor), 1));
            rec.push(opt(motion.map(|m| m.offset.x), 2));
            rec.push(opt(motion.map(|m| m.offset.y), 2));
            rec.push(opt(r.strip_across, 3));
            rec.push(opt(p.and_then(|p| p.colour_beside), 4));
        }
        if self.columns.world {
            match &r.world {
                Some(w) => {
                    let (c, v, s) = (w.ellipse.centre, w.velocity, w.ellipse.shape);
                    // A value that rounds to zero is written as 0, not -0.0000 (a map that
                    // turns the axes gives -0.0 for a zero velocity).
                    let unsigned =
                        |x: f64, d: i32| num(if x.abs() < 0.5 * 10f64.powi(-d) { 0.0 } else { x }, d as usize);
                    rec.extend([c.x, c.y, v.x, v.y].map(|x| unsigned(x, 4)));
                    rec.extend([s[(0, 0)], s[(0, 1)], s[(1, 1)]].map(|x| unsigned(x, 8)));
                }
                None => rec.extend(std::iter::repeat_n(String::new(), CSV_WORLD.len())),
            }
        }
        if self.columns.lookahead {
            match &r.lookahead {
                Some(l) => {
                    let (c, s) = (l.in_last_image.centre, l.in_last_image.shape);
                    rec.extend([c.x, c.y].map(|v| num(v, 3)));
                    rec.extend([s[(0, 0)], s[(0, 1)], s[(1, 1)]].map(|v| num(v, 4)));
                }
                None => rec.extend(std::iter::repeat_n(String::new(), CSV_AHEAD.len())),
            }
        }
        self.inner.write_record(&rec)?;
        Ok(())
    }

    fn finish(self: Box<Self>, _summary: &dyn Summary) -> io::Result<()> {
        let f = self.inner.into_inner().map_err(|e| e.into_error())?;
        f.commit()
    }
}

/// The track in MOT format (`frame,id,x,y,w,h,conf,-1,-1,-1`), a row per frame with an estimate.
pub struct MotSink {
    path: PathBuf,
    out: AtomicFile,
}

impl MotSink {
    pub fn create(path: &Path) -> io::Result<MotSink> {
        Ok(MotSink { path: path.to_path_buf(), out: AtomicFile::create(path)? })
    }
}

impl ResultSink for MotSink {
    fn path(&self) -> &Path {
        &self.path
    }

    fn write(&mut self, r: &FrameResult) -> io::Result<()> {
        self.write_other(r, 1)
    }

    fn write_other(&mut self, r: &FrameResult, id: usize) -> io::Result<()> {
        let Some(e) = &r.estimate else { return Ok(()) };
        let b = &e.bbox;
        writeln!(self.out, "{},{id},{:.2},{:.2},{:.2},{:.2},1,-1,-1,-1", r.index + 1, b.x, b.y, b.w, b.h)
    }

    fn finish(self: Box<Self>, _summary: &dyn Summary) -> io::Result<()> {
        self.out.commit()
    }
}

/// The run's summary as pretty JSON; frames are not written one by one.
pub struct JsonSummarySink {
    path: PathBuf,
    out: AtomicFile,
}

impl JsonSummarySink {
    pub fn create(path: &Path) -> io::Result<JsonSummarySink> {
        Ok(JsonSummarySink { path: path.to_path_buf(), out: AtomicFile::create(path)? })
    }
}

impl ResultSink for JsonSummarySink {
    fn path(&self) -> &Path {
        &self.path
    }

    fn write(&mut self, _r: &FrameResult) -> io::Result<()> {
        Ok(())
    }

    fn finish(mut self: Box<Self>, summary: &dyn Summary) -> io::Result<()> {
        summary.write_json(&mut self.out)?;
        writeln!(self.out)?;
        self.out.commit()
    }
}
