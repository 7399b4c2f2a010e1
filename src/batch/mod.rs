//! Many clips (`ellitrack batch`, DESIGN.md §6): the manifest, clip names, shards, and the
//! decision to skip a clip that is already done. Planning only — this module opens no video and
//! knows no command line; [`run`] runs the clips through the same `run_track` as `track`, and
//! [`report`] merges their summaries.
//!
//! A clip's outputs go to `OUT/NAME/`. Its `.done` record (JSON) is written atomically, and
//! last: it holds what the outputs were made from (the input's and ground truth's size and
//! modification time, the effective settings, the version) and the size of every output. A clip
//! is skipped only when all of that still matches; anything else — no `.done` (never run,
//! interrupted, killed, failed), a changed input, config or version, an output missing or of
//! another size — redoes it from the start.

pub mod report;
pub mod run;

use crate::error::{Error, Result};
use crate::geometry::BBox;
use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

/// The per-clip record of a finished clip, written last.
pub const DONE_FILE: &str = ".done";
/// The one-line reason of a clip's last failure (removed when it succeeds).
pub const FAILED_FILE: &str = ".failed";
/// Per-clip outputs inside `OUT/NAME/`.
pub const CSV_FILE: &str = "estimates.csv";
pub const SUMMARY_FILE: &str = "summary.json";
pub const MOT_FILE: &str = "mot.txt";
pub const CLIP_STEM: &str = "annotated";
pub const FRAMES_DIR: &str = "frames";
/// Extensions of the files a folder manifest takes as clips.
pub const VIDEO_EXTENSIONS: [&str; 11] = ["mp4", "avi", "mkv", "mov", "m4v", "webm", "mpg", "mpeg", "wmv", "ts", "ogv"];
/// The columns a CSV manifest may have (only `input` is required).
pub const MANIFEST_COLUMNS: [&str; 4] = ["input", "init_box", "gt", "name"];

/// Where the first box comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum InitBox {
    /// Acquire by motion (or the batch-wide `--init-box`).
    Default,
    Given(BBox),
    /// The first box of the clip's ground truth (the OTB protocol): `init_box` = `gt`.
    FromGt,
}

/// One clip of a manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// Unique within the manifest: the folder under OUT.
    pub name: String,
    /// The input as the manifest gives it (what the report shows, the same wherever it runs).
    pub input_given: String,
    /// The input resolved against the manifest's folder (what is opened).
    pub input: String,
    pub init_box: InitBox,
    /// More vehicles tracked at once (the manifest's `init_box` holds boxes after the first,
    /// `;`-separated): their first boxes.
    pub more_boxes: Vec<BBox>,
    /// The ground truth resolved against the manifest's folder, and as the manifest gives it.
    pub gt: Option<PathBuf>,
    pub gt_given: Option<String>,
    /// Where the clip was listed, for messages: `list.csv line 4` or `clips/a.mp4`.
    pub origin: String,
}

/// Reads a manifest: a CSV file (`input,init_box,gt,name`) or a folder of clips. Clips come back
/// sorted by name (natural order: `2` before `10`). `exclude` (the output folder) is never
/// taken as a clip. Names are checked up front: a collision or a bad name is an error naming
/// both lines.
pub fn read_manifest(path: &Path, exclude: Option<&Path>) -> Result<Vec<Clip>> {
    let meta =
        std::fs::metadata(path).map_err(|e| Error::input(path.display(), format!("cannot read the manifest: {e}")))?;
    let mut clips = if meta.is_dir() { read_folder(path, exclude)? } else { read_csv(path)? };
    if clips.is_empty() {
        return Err(Error::input(path.display(), "the manifest lists no clips"));
    }
    check_unique(&clips)?;
    clips.sort_by(|a, b| natord::compare(&a.name, &b.name));
    Ok(clips)
}

fn read_folder(dir: &Path, exclude: Option<&Path>) -> Result<Vec<Clip>> {
    let err = |e: std::io::Error| Error::input(dir.display(), format!("cannot read the folder: {e}"));
    let exclude = exclude.and_then(|p| p.canonicalize().ok());
    let mut clips = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(err)? {
        let entry = entry.map_err(err)?;
        let file_name = entry.file_name().to_string_lossy().into_owned();
        if file_name.starts_with('.') {
            continue;
        }
        let path = entry.path();
        let is_dir = path.is_dir();
        if is_dir && exclude.is_some() && path.canonicalize().ok() == exclude {
            continue;
        }
        let is_video = path.is_file()
            && path
                .extension()
                .is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.to_string_lossy().to_lowercase().as_str()));
        if !(is_dir || is_video) {
            continue;
        }
        clips.push(Clip {
            name: derive_name(&file_name, !is_dir),
            input_given: file_name,
            input: path.display().to_string(),
            init_box: InitBox::Default,
            more_boxes: Vec::new(),
            gt: None,
            gt_given: None,
            origin: path.display().to_string(),
        });
    }
    Ok(clips)
}

fn read_csv(path: &Path) -> Result<Vec<Clip>> {
    let shown = path.display().to_string();
    let base = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .flexible(false)
        .from_path(path)
        .map_err(|e| Error::input(&shown, format!("cannot read the manifest: {e}")))?;
    let headers = rd.headers().map_err(|e| Error::input(&shown, format!("bad header: {e}")))?.clone();
    let mut col: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, h) in headers.iter().enumerate() {
        let Some(known) = MANIFEST_COLUMNS.iter().find(|c| **c == h) else {
            return Err(Error::input(
                &shown,
                format!("unknown column {h:?} in the header (the columns are {})", MANIFEST_COLUMNS.join(",")),
            ));
        };
        if col.insert(known, i).is_some() {
            return Err(Error::input(&shown, format!("column {h:?} appears twice in the header")));
        }
    }
    let Some(&input_col) = col.get("input") else {
        return Err(Error::input(
            &shown,
            "the header has no `input` column (input,init_box,gt,name; only input is required)",
        ));
    };
    let mut clips = Vec::new();
    for rec in rd.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| format!("line {}: ", p.line())).unwrap_or_default();
            Error::input(&shown, format!("{line}{e}"))
        })?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let at = |msg: String| Error::input(&shown, format!("line {line}: {msg}"));
        let field = |c: &str| col.get(c).and_then(|&i| rec.get(i)).filter(|v| !v.is_empty());
        let input_given = rec.get(input_col).unwrap_or("").to_string();
        if input_given.is_empty() {
            return Err(at("empty input".into()));
        }
        if input_given.starts_with("camera:") {
            return Err(at(format!("{input_given} is a live camera, not a clip: a batch reads files")));
        }
        // The first vehicle's box (or `gt`), then any more vehicles' boxes, `;`-separated.
        let mut parts = field("init_box").map(|v| v.split(';').map(str::trim)).into_iter().flatten();
        let bad = |v: &str, e: String| {
            at(format!("init_box {v:?}: {e} (X,Y,W,H in quotes, or `gt`; more vehicles after `;`)"))
        };
        let init_box = match parts.next() {
            None => InitBox::Default,
            Some("gt") => InitBox::FromGt,
            Some(v) => InitBox::Given(v.parse::<BBox>().map_err(|e| bad(v, e.to_string()))?),
        };
        let more_boxes =
            parts.map(|v| v.parse::<BBox>().map_err(|e| bad(v, e.to_string()))).collect::<Result<Vec<_>>>()?;
        if init_box == InitBox::Default && !more_boxes.is_empty() {
            return Err(at("init_box: more vehicles need the first one's box too".into()));
        }
        let gt = field("gt").map(|g| resolve(base, g));
        if init_box == InitBox::FromGt && gt.is_none() {
            return Err(at("init_box is `gt` but the gt column is empty".into()));
        }
        let name = match field("name") {
            Some(n) => {
                check_name(n).map_err(|m| at(format!("name {n:?}: {m}")))?;
                n.to_string()
            }
            None => derive_name(&input_given, !input_given.contains('%') && !resolve(base, &input_given).is_dir()),
        };
        clips.push(Clip {
            name,
            input: resolve(base, &input_given).display().to_string(),
            input_given,
            init_box,
            more_boxes,
            gt,
            gt_given: field("gt").map(str::to_string),
            origin: format!("{shown} line {line}"),
        });
    }
    Ok(clips)
}

/// A manifest path: relative ones resolve against the manifest's folder.
fn resolve(base: &Path, p: &str) -> PathBuf {
    let p = Path::new(p);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

/// A clip's name from its path as the manifest gives it: the path's components (`.`, `..`
/// and the root dropped) joined by `-`, the file's extension dropped, and any character outside
/// `A-Z a-z 0-9 . _ -` replaced by `_`. So `s1/clip.avi` and `s2/clip.avi` are `s1-clip` and
/// `s2-clip`, and a name never depends on the other clips of the manifest.
pub fn derive_name(given: &str, is_file: bool) -> String {
    let mut p = PathBuf::from(given);
    if is_file {
        p.set_extension("");
    }
    let parts: Vec<String> = p
        .components()
        .filter_map(|c| match c {
            Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            _ => None,
        })
        .collect();
    let joined = parts.join("-");
    let clean: String = joined
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') { c } else { '_' })
        .collect();
    let clean = clean.trim_start_matches('.').to_string();
    if clean.is_empty() {
        "clip".into()
    } else {
        clean
    }
}

/// A name given in a manifest must be a plain folder name.
pub fn check_name(n: &str) -> std::result::Result<(), String> {
    if n.starts_with('.') {
        return Err("must not start with `.`".into());
    }
    if let Some(c) = n.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))) {
        return Err(format!("{c:?} is not allowed (letters, digits, `.`, `_` and `-` only)"));
    }
    Ok(())
}

/// Refuses two clips with one name, naming both.
pub fn check_unique(clips: &[Clip]) -> Result<()> {
    let mut seen: BTreeMap<&str, &Clip> = BTreeMap::new();
    for c in clips {
        if let Some(first) = seen.insert(&c.name, c) {
            return Err(Error::Usage(format!(
                "two clips are named {:?} ({} and {}): give one of them a name in the manifest's `name` column",
                c.name, first.origin, c.origin
            )));
        }
    }
    Ok(())
}

/// One of N slices of a manifest: clip i (0-based, in name order) belongs to shard i mod N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("expected I/N with 0 <= I < N (e.g. 0/4), got {s:?}");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// The environment variables a shard index is read from: a Slurm array task, a Kubernetes
/// Indexed Job's pod. Never `SLURM_ARRAY_TASK_COUNT`: a re-submission of one failed index
/// (`sbatch --array=3`) sees a count of 1, and would then take every clip.
pub const SHARD_INDEX_VARS: [&str; 2] = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"];

/// The shard this run takes: `--shard I/N` when given; otherwise the index from
/// [`SHARD_INDEX_VARS`] with N from `--shards N`; otherwise every clip.
pub fn choose_shard(
    shard: Option<Shard>,
    shards: Option<usize>,
    env: impl Fn(&str) -> Option<String>,
) -> Result<Option<Shard>> {
    if let Some(s) = shard {
        if shards.is_some_and(|n| n != s.count) {
            return Err(Error::Usage(format!("--shard {s} and --shards {} disagree", shards.unwrap_or(0))));
        }
        return Ok(Some(s));
    }
    let found: Vec<(&str, String)> = SHARD_INDEX_VARS.iter().filter_map(|v| env(v).map(|x| (*v, x))).collect();
    match (shards, found.as_slice()) {
        (None, []) => Ok(None),
        (Some(0), _) => Err(Error::Usage("--shards must be at least 1".into())),
        (Some(n), []) => Err(Error::Usage(format!(
            "--shards {n} needs the shard's index: run as a Slurm array task (SLURM_ARRAY_TASK_ID) or an Indexed Job (JOB_COMPLETION_INDEX), or say --shard I/{n}"
        ))),
        (None, [(var, v), ..]) => Err(Error::Usage(format!(
            "{var}={v} is set but --shards N is not given: say how many shards the manifest is cut into (SLURM_ARRAY_TASK_COUNT is not used: a re-submitted index sees 1)"
        ))),
        (Some(_), [(a, _), (b, _), ..]) => {
            Err(Error::Usage(format!("both {a} and {b} are set: say --shard I/N to choose")))
        }
        (Some(n), [(var, v)]) => {
            let index: usize =
                v.trim().parse().map_err(|_| Error::Usage(format!("{var}={v:?} is not a shard index")))?;
            if index >= n {
                return Err(Error::Usage(format!(
                    "{var}={index} but --shards {n}: indices run from 0 to {} (sbatch --array=0-{})",
                    n - 1,
                    n - 1
                )));
            }
            Ok(Some(Shard { index, count: n }))
        }
    }
}

/// The clips of one shard, in order.
pub fn select_shard(clips: Vec<Clip>, shard: Option<Shard>) -> Vec<Clip> {
    match shard {
        None => clips,
        Some(s) => clips.into_iter().enumerate().filter(|(i, _)| i % s.count == s.index).map(|(_, c)| c).collect(),
    }
}

/// What an input looked like: for a file its size and modification time; for a folder (of
/// frames, or a printf pattern's folder) the count and total size of the files in it and the
/// latest modification time of them and of the folders.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Stamp {
    pub size: u64,
    pub mtime_s: i64,
    pub mtime_ns: u32,
    pub files: u64,
}

/// Folder levels a [`Stamp`] looks into (an OTB sequence keeps its frames in `img/`).
const STAMP_DEPTH: usize = 3;

impl Stamp {
    /// `None` when the path cannot be read (the run then says why).
    pub fn of(path: &Path) -> Option<Stamp> {
        let meta = std::fs::metadata(path).ok()?;
        let mut s = Stamp { size: 0, mtime_s: i64::MIN, mtime_ns: 0, files: 0 };
        s.add(path, &meta, STAMP_DEPTH);
        Some(s)
    }

    fn add(&mut self, path: &Path, meta: &std::fs::Metadata, depth: usize) {
        use std::os::unix::fs::MetadataExt;
        let t = (meta.mtime(), meta.mtime_nsec() as u32);
        if t > (self.mtime_s, self.mtime_ns) {
            (self.mtime_s, self.mtime_ns) = t;
        }
        if meta.is_file() {
            self.size += meta.len();
            self.files += 1;
        } else if meta.is_dir() && depth > 0 {
            let Ok(rd) = std::fs::read_dir(path) else { return };
            for e in rd.flatten() {
                if let Ok(m) = std::fs::metadata(e.path()) {
                    self.add(&e.path(), &m, depth - 1);
                }
            }
        }
    }
}

/// What a clip's outputs are made from: equal keys, equal outputs.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Key {
    pub version: String,
    /// The input as the manifest gives it.
    pub input: String,
    pub input_stamp: Option<Stamp>,
    /// The ground truth as the manifest gives it.
    pub gt: Option<String>,
    pub gt_stamp: Option<Stamp>,
    /// The effective settings (the whole config after overrides, the first box, the options
    /// that change outputs) as compact JSON text: compared as text, so a float read back
    /// never differs by a rounding.
    pub settings: String,
}

/// The `.done` record: the key, then each output's size (`frames/` counts its files).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Done {
    pub key: Key,
    pub outputs: BTreeMap<String, u64>,
}

/// Skip a clip, or run it and why.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    Skip,
    Run(String),
}

/// Decides from the clip's previous `.done` (`None`: absent; `Some(Err)`: unreadable), the key
/// the outputs would be made from now, and the current size of each output (`None`: missing).
pub fn decide(
    previous: Option<std::result::Result<Done, String>>,
    now: &Key,
    output_size: impl Fn(&str) -> Option<u64>,
) -> Decision {
    let done = match previous {
        None => return Decision::Run(format!("no {DONE_FILE}: never run, or stopped or failed before its end")),
        Some(Err(e)) => return Decision::Run(format!("its {DONE_FILE} is unreadable ({e})")),
        Some(Ok(d)) => d,
    };
    let k = &done.key;
    if now.input_stamp.is_none() {
        return Decision::Run("its input cannot be read".into());
    }
    let why = if k.version != now.version {
        Some(format!("made by version {}, this is {}", k.version, now.version))
    } else if k.input != now.input {
        Some(format!("its input was {}, now {}", k.input, now.input))
    } else if k.input_stamp != now.input_stamp {
        Some("its input changed (size or modification time)".into())
    } else if k.gt != now.gt || k.gt_stamp != now.gt_stamp {
        Some("its ground truth changed".into())
    } else if k.settings != now.settings {
        Some(format!("the settings changed ({})", settings_diff(&k.settings, &now.settings)))
    } else {
        done.outputs
            .iter()
            .find(|(f, size)| output_size(f) != Some(**size))
            .map(|(f, _)| format!("its output {f} is missing or changed"))
    };
    match why {
        Some(w) => Decision::Run(w),
        None => Decision::Skip,
    }
}

/// The first setting that differs between two settings texts, as a dotted path.
fn settings_diff(a: &str, b: &str) -> String {
    fn walk(a: &serde_json::Value, b: &serde_json::Value, path: &str) -> Option<String> {
        use serde_json::Value::Object;
        match (a, b) {
            (Object(x), Object(y)) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                keys.into_iter().find_map(|k| {
                    let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                    match (x.get(k), y.get(k)) {
                        (Some(u), Some(v)) => walk(u, v, &p),
                        _ => Some(p),
                    }
                })
            }
            _ if a == b => None,
            _ => Some(if path.is_empty() { "settings".into() } else { path.into() }),
        }
    }
    match (serde_json::from_str(a), serde_json::from_str(b)) {
        (Ok(x), Ok(y)) => walk(&x, &y, "").unwrap_or_else(|| "formatting".into()),
        _ => "unreadable".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clip(name: &str) -> Clip {
        Clip {
            name: name.into(),
            input_given: format!("{name}.avi"),
            input: format!("/x/{name}.avi"),
            init_box: InitBox::Default,
            more_boxes: Vec::new(),
            gt: None,
            gt_given: None,
            origin: format!("m.csv line {}", name.len()),
        }
    }

    #[test]
    fn names_come_from_the_whole_relative_path() {
        assert_eq!(derive_name("s1/clip.avi", true), "s1-clip");
        assert_eq!(derive_name("./a/../b c/x.y.mp4", true), "a-b_c-x.y");
        assert_eq!(derive_name("/data/otb/Car1", false), "data-otb-Car1");
        assert_eq!(derive_name("img/%04d.jpg", false), "img-_04d.jpg");
        assert_eq!(derive_name(".hidden.avi", true), "hidden");
        assert_eq!(derive_name("..", false), "clip");
    }

    #[test]
    fn given_names_must_be_plain_folder_names() {
        assert!(check_name("run-1.b_2").is_ok());
        assert!(check_name("../x").is_err());
        assert!(check_name("a/b").is_err());
        assert!(check_name(".done").is_err());
        assert!(check_name("(mean)").is_err());
    }

    #[test]
    fn a_name_collision_names_both_lines() {
        let mut b = clip("a");
        b.origin = "m.csv line 9".into();
        let e = check_unique(&[clip("a"), clip("b"), b]).unwrap_err().to_string();
        assert!(e.contains("\"a\"") && e.contains("m.csv line 1") && e.contains("m.csv line 9"), "{e}");
    }

    #[test]
    fn shards_take_every_nth_clip_and_together_all_once() {
        let clips: Vec<Clip> = (0..10).map(|i| clip(&format!("c{i}"))).collect();
        let mut seen = Vec::new();
        for index in 0..4 {
            let part = select_shard(clips.clone(), Some(Shard { index, count: 4 }));
            // 10 clips over 4 shards: 3, 3, 2, 2
            assert_eq!(part.len(), if index < 2 { 3 } else { 2 });
            seen.extend(part.into_iter().map(|c| c.name));
        }
        seen.sort_by(|a, b| natord::compare(a, b));
        assert_eq!(seen, clips.iter().map(|c| c.name.clone()).collect::<Vec<_>>());
        let one = select_shard(clips.clone(), Some(Shard { index: 1, count: 4 }));
        assert_eq!(one.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), ["c1", "c5", "c9"]);
    }

    #[test]
    fn shard_parsing() {
        assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 2, count: 4 }));
        assert!("4/4".parse::<Shard>().is_err());
        assert!("1/0".parse::<Shard>().is_err());
        assert!("1".parse::<Shard>().is_err());
    }

    #[test]
    fn shard_index_from_the_environment_with_count_from_the_flag() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
        };
        let slurm = env(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "1")]);
        // a re-submitted index sees COUNT=1; the count is --shards
        assert_eq!(choose_shard(None, Some(4), slurm).unwrap(), Some(Shard { index: 3, count: 4 }));
        let k8s = env(&[("JOB_COMPLETION_INDEX", "0")]);
        assert_eq!(choose_shard(None, Some(2), k8s).unwrap(), Some(Shard { index: 0, count: 2 }));
        // the flag wins over the environment
        let given = Some(Shard { index: 1, count: 2 });
        assert_eq!(choose_shard(given, None, env(&[("SLURM_ARRAY_TASK_ID", "0")])).unwrap(), given);
        assert_eq!(choose_shard(None, None, env(&[])).unwrap(), None);
        let e = choose_shard(None, None, env(&[("SLURM_ARRAY_TASK_ID", "1")])).unwrap_err().to_string();
        assert!(e.contains("--shards"), "{e}");
        let e = choose_shard(None, Some(4), env(&[("SLURM_ARRAY_TASK_ID", "4")])).unwrap_err().to_string();
        assert!(e.contains("0 to 3"), "{e}");
        assert!(choose_shard(None, Some(4), env(&[])).is_err());
        assert!(choose_shard(None, Some(4), env(&[("SLURM_ARRAY_TASK_ID", "x")])).is_err());
        assert!(
            choose_shard(None, Some(2), env(&[("SLURM_ARRAY_TASK_ID", "0"), ("JOB_COMPLETION_INDEX", "1")])).is_err()
        );
    }

    fn key() -> Key {
        Key {
            version: "0.1.0".into(),
            input: "a.avi".into(),
            input_stamp: Some(Stamp { size: 10, mtime_s: 5, mtime_ns: 7, files: 1 }),
            gt: None,
            gt_stamp: None,
            settings: r#"{"config":{"filter":{"sigma_px":1.0}},"fps":null}"#.into(),
        }
    }

    #[test]
    fn a_clip_is_skipped_only_when_everything_matches() {
        let outputs: BTreeMap<String, u64> = [("estimates.csv".to_string(), 100u64)].into();
        let done = Done { key: key(), outputs: outputs.clone() };
        let sizes = |f: &str| outputs.get(f).copied();
        assert_eq!(decide(Some(Ok(done.clone())), &key(), sizes), Decision::Skip);
        assert!(matches!(decide(None, &key(), sizes), Decision::Run(_)));
        assert!(matches!(decide(Some(Err("eof".into())), &key(), sizes), Decision::Run(_)));
        let mut k = key();
        k.input_stamp.as_mut().unwrap().mtime_ns += 1;
        assert_eq!(
            decide(Some(Ok(done.clone())), &k, sizes),
            Decision::Run("its input changed (size or modification time)".into())
        );
        let mut k = key();
        k.version = "0.2.0".into();
        assert!(matches!(decide(Some(Ok(done.clone())), &k, sizes), Decision::Run(w) if w.contains("0.2.0")));
        let mut k = key();
        k.settings = r#"{"config":{"filter":{"sigma_px":2.0}},"fps":null}"#.into();
        assert_eq!(
            decide(Some(Ok(done.clone())), &k, sizes),
            Decision::Run("the settings changed (config.filter.sigma_px)".into())
        );
        let mut k = key();
        k.input_stamp = None;
        assert!(matches!(decide(Some(Ok(done.clone())), &k, sizes), Decision::Run(_)));
        // an output cut short, or gone
        assert!(
            matches!(decide(Some(Ok(done.clone())), &key(), |_| Some(99)), Decision::Run(w) if w.contains("estimates.csv"))
        );
        assert!(matches!(decide(Some(Ok(done)), &key(), |_| None), Decision::Run(_)));
    }

    #[test]
    fn stamps_see_a_rewrite_of_a_file_in_a_folder() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("img")).unwrap();
        std::fs::write(dir.path().join("img/1.png"), b"abc").unwrap();
        std::fs::write(dir.path().join("img/2.png"), b"de").unwrap();
        let a = Stamp::of(dir.path()).unwrap();
        assert_eq!((a.files, a.size), (2, 5));
        std::fs::write(dir.path().join("img/2.png"), b"def").unwrap();
        let b = Stamp::of(dir.path()).unwrap();
        assert_eq!((b.files, b.size), (2, 6));
        assert!(Stamp::of(&dir.path().join("nope")).is_none());
    }

    #[test]
    fn csv_manifest_resolves_paths_and_reads_boxes() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("s1")).unwrap();
        let m = dir.path().join("m.csv");
        std::fs::write(
            &m,
            "input,init_box,gt,name\n# a comment\ns2/clip.avi,,,\ns1/clip.avi,\"1,2,3,4\",s1/gt.txt,first\n/abs/x.mp4,gt,/abs/gt.txt,\n",
        )
        .unwrap();
        let clips = read_manifest(&m, None).unwrap();
        let names: Vec<&str> = clips.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["abs-x", "first", "s2-clip"]);
        assert_eq!(clips[1].input, dir.path().join("s1/clip.avi").display().to_string());
        assert_eq!(clips[1].input_given, "s1/clip.avi");
        assert_eq!(clips[1].init_box, InitBox::Given(BBox::new(1.0, 2.0, 3.0, 4.0)));
        assert_eq!(clips[1].gt, Some(dir.path().join("s1/gt.txt")));
        assert_eq!(clips[0].init_box, InitBox::FromGt);
        assert_eq!(clips[0].input, "/abs/x.mp4");
        assert!(clips.iter().all(|c| c.more_boxes.is_empty()));
        // More vehicles after the first box (or `gt`), `;`-separated.
        std::fs::write(
            &m,
            "input,init_box,gt
a.avi,\"1,2,3,4; 5,6,7,8\",\nb.avi,\"gt;9,9,9,9\",b.txt\n",
        )
        .unwrap();
        let clips = read_manifest(&m, None).unwrap();
        assert_eq!(clips[0].init_box, InitBox::Given(BBox::new(1.0, 2.0, 3.0, 4.0)));
        assert_eq!(clips[0].more_boxes, [BBox::new(5.0, 6.0, 7.0, 8.0)]);
        assert_eq!(
            (&clips[1].init_box, &clips[1].more_boxes[..]),
            (&InitBox::FromGt, &[BBox::new(9.0, 9.0, 9.0, 9.0)][..])
        );
    }

    #[test]
    fn csv_manifest_errors_name_the_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let m = dir.path().join("m.csv");
        let cases = [
            ("clip,gt\na.avi,\n", "unknown column \"clip\""),
            ("gt\nx.txt\n", "no `input` column"),
            ("input,init_box\na.avi,\"1,2,3\"\n", "line 2: init_box"),
            ("input,name\na.avi,../up\n", "line 2: name \"../up\""),
            ("input,name\na.avi,x\nb.avi,x\n", "line 2 and"),
            ("input,init_box\na.avi,gt\n", "gt column is empty"),
            ("input,init_box\na.avi,\"1,2,3,4;5,6\"\n", "line 2: init_box \"5,6\""),
            ("input,init_box\na.avi,\";1,2,3,4\"\n", "line 2: init_box \"\""),
            ("input\ncamera:0\n", "live camera"),
            ("input\n", "lists no clips"),
        ];
        for (text, want) in cases {
            std::fs::write(&m, text).unwrap();
            let e = read_manifest(&m, None).unwrap_err().to_string();
            assert!(e.contains(want), "{text:?}: {e}");
            assert!(e.contains("m.csv"), "{e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }

    #[test]
    fn folder_manifest_takes_videos_and_frame_folders_in_natural_order() {
        let dir = tempfile::tempdir().unwrap();
        for f in ["c10.mp4", "c2.avi", "notes.txt", ".hidden.mp4"] {
            std::fs::write(dir.path().join(f), b"x").unwrap();
        }
        std::fs::create_dir(dir.path().join("seq")).unwrap();
        std::fs::create_dir(dir.path().join("out")).unwrap();
        let clips = read_manifest(dir.path(), Some(&dir.path().join("out"))).unwrap();
        let names: Vec<&str> = clips.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["c2", "c10", "seq"]);
        std::fs::write(dir.path().join("c2.mkv"), b"x").unwrap();
        let e = read_manifest(dir.path(), None).unwrap_err().to_string();
        assert!(e.contains("\"c2\"") && e.contains("c2.avi") && e.contains("c2.mkv"), "{e}");
    }
}
