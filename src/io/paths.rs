//! Guards against destroying data before any work starts: no output may land on an input (the
//! clip, its frame folder, the ground truth, the config) or on another output, and every output
//! folder must exist. Files are compared by device and inode where they exist and by canonical
//! path otherwise, so `./x.mp4`, `x.mp4` and a hard link are the same file. Special files
//! (`/dev/null`, FIFOs) are not regular outputs and may be shared.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// One path a command reads or writes, with the flag that names it in messages.
#[derive(Debug, Clone)]
pub struct Named<'a> {
    pub flag: &'a str,
    pub path: &'a Path,
}

impl<'a> Named<'a> {
    pub fn new(flag: &'a str, path: &'a Path) -> Self {
        Self { flag, path }
    }
}

/// What a path is on disk, for comparing.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Identity {
    /// (device, inode) of an existing file or folder.
    inode: Option<(u64, u64)>,
    /// The canonical path (for one that does not exist yet: its folder's, plus its name).
    canonical: PathBuf,
    /// An existing file that is neither a regular file nor a folder (a device, a FIFO).
    special: bool,
}

fn identity(p: &Path) -> Option<Identity> {
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    match std::fs::metadata(p) {
        Ok(m) => {
            let t = m.file_type();
            Some(Identity {
                inode: Some((m.dev(), m.ino())),
                canonical: std::fs::canonicalize(p).ok()?,
                special: t.is_char_device() || t.is_block_device() || t.is_fifo() || t.is_socket(),
            })
        }
        Err(_) => {
            let name = p.file_name()?;
            let parent = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            Some(Identity { inode: None, canonical: std::fs::canonicalize(parent).ok()?.join(name), special: false })
        }
    }
}

fn same(a: &Identity, b: &Identity) -> bool {
    match (a.inode, b.inode) {
        (Some(x), Some(y)) => x == y,
        _ => a.canonical == b.canonical,
    }
}

/// The file or folder an INPUT argument reads: a video file, a folder of frames, or the folder
/// of a printf pattern (`img/%04d.jpg`); `None` for a live camera.
pub fn input_location(input: &str) -> Option<PathBuf> {
    if input.starts_with("camera:") {
        return None;
    }
    let p = Path::new(input);
    if input.contains('%') {
        return Some(p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf());
    }
    Some(p.to_path_buf())
}

/// Refuses (one line naming both flags and the path) an output on an input or on another
/// output, and an output whose folder does not exist. Nothing is written by this check.
pub fn check(inputs: &[Named<'_>], outputs: &[Named<'_>]) -> Result<()> {
    let ins: Vec<(&Named<'_>, Identity)> = inputs.iter().filter_map(|n| identity(n.path).map(|i| (n, i))).collect();
    let mut outs: Vec<(&Named<'_>, Identity)> = Vec::with_capacity(outputs.len());
    for o in outputs {
        let parent = o.path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !parent.is_dir() {
            return Err(Error::output(
                o.path.display(),
                format!("{}: the output folder {} does not exist (nothing was written)", o.flag, parent.display()),
            ));
        }
        let Some(id) = identity(o.path) else { continue };
        if let Some((i, _)) = ins.iter().find(|(_, i)| same(i, &id)) {
            return Err(Error::Usage(format!(
                "{} {} is the same file as {} {}: refusing to overwrite an input (nothing was written)",
                o.flag,
                o.path.display(),
                i.flag,
                i.path.display()
            )));
        }
        if !id.special {
            if let Some((other, _)) = outs.iter().find(|(_, j)| same(j, &id)) {
                return Err(Error::Usage(format!(
                    "{} and {} both write {}: give each output its own path (nothing was written)",
                    other.flag,
                    o.flag,
                    o.path.display()
                )));
            }
        }
        outs.push((o, id));
    }
    Ok(())
}

/// Refuses an output folder (of frames) that is an input, or that holds an input file.
pub fn check_folder(inputs: &[Named<'_>], folder: &Named<'_>) -> Result<()> {
    let Some(dir) = identity(folder.path) else { return Ok(()) };
    for i in inputs {
        let Some(id) = identity(i.path) else { continue };
        let holds = id.canonical.parent() == Some(dir.canonical.as_path());
        if same(&id, &dir) || holds {
            return Err(Error::Usage(format!(
                "{} {} {} {} {}: frames would be written over it (nothing was written)",
                folder.flag,
                folder.path.display(),
                if holds { "holds" } else { "is" },
                i.flag,
                i.path.display()
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_file_by_any_name_and_special_files_shared() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let a = dir.join("a.mp4");
        std::fs::write(&a, b"x").unwrap();
        let link = dir.join("link.mp4");
        std::fs::hard_link(&a, &link).unwrap();
        let dotted = dir.join(".").join("a.mp4");
        let input = [Named::new("INPUT", &a)];
        let e = check(&input, &[Named::new("--csv", &link)]).unwrap_err().to_string();
        assert!(e.contains("--csv") && e.contains("INPUT") && e.contains("refusing"), "{e}");
        assert!(check(&input, &[Named::new("-o", &dotted)]).is_err());
        // two outputs on one new path
        let new = dir.join("new.csv");
        let e = check(&[], &[Named::new("--csv", &new), Named::new("--mot", &new)]).unwrap_err().to_string();
        assert!(e.contains("--csv and --mot both write"), "{e}");
        // /dev/null may take several outputs; distinct new files are fine
        let null = Path::new("/dev/null");
        assert!(check(&input, &[Named::new("--csv", null), Named::new("--mot", null)]).is_ok());
        assert!(check(&input, &[Named::new("--csv", &new), Named::new("--mot", &dir.join("m.csv"))]).is_ok());
        // a missing folder is named
        let e = check(&[], &[Named::new("--summary-json", &dir.join("nope/s.json"))]).unwrap_err().to_string();
        assert!(e.contains("does not exist"), "{e}");
        // a frame folder output on the input frame folder
        let frames = dir.join("frames");
        std::fs::create_dir(&frames).unwrap();
        let e = check_folder(&[Named::new("INPUT", &frames)], &Named::new("--frames-dir", &dir.join("frames/.")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--frames-dir") && e.contains("written over it"), "{e}");
        assert!(check_folder(&[Named::new("INPUT", &frames)], &Named::new("--frames-dir", &dir.join("out"))).is_ok());
    }

    #[test]
    fn input_locations() {
        assert_eq!(input_location("camera:0"), None);
        assert_eq!(input_location("img/%04d.jpg"), Some(PathBuf::from("img")));
        assert_eq!(input_location("%04d.jpg"), Some(PathBuf::from(".")));
        assert_eq!(input_location("x.mp4"), Some(PathBuf::from("x.mp4")));
    }
}
