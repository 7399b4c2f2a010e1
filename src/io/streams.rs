//! How many video streams a container file holds (ISO BMFF: mp4/mov/m4v; Matroska: mkv/webm;
//! AVI), read from its headers, so a run can say which one it reads: OpenCV's FFmpeg backend
//! decodes the first video stream and says nothing of the others. `None` for other formats or
//! when the headers cannot be read. No decoding, no OpenCV.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// Largest header read into memory (a `moov` box, the start of a Matroska or AVI file).
const MAX_HEADER_BYTES: u64 = 64 << 20;

/// Video streams in the container at `path`, by its extension; `None` when unknown.
pub fn video_streams(path: &Path) -> Option<usize> {
    let ext = path.extension()?.to_string_lossy().to_lowercase();
    let mut f = File::open(path).ok()?;
    match ext.as_str() {
        "mp4" | "mov" | "m4v" | "3gp" => mp4_video_tracks(&mut f),
        "mkv" | "webm" => {
            let head = read_head(&mut f, 4 << 20)?;
            Some(matroska_video_tracks(&head))
        }
        "avi" => {
            let head = read_head(&mut f, 1 << 20)?;
            Some(avi_video_streams(&head))
        }
        _ => None,
    }
}

fn read_head(f: &mut File, n: u64) -> Option<Vec<u8>> {
    let mut v = Vec::new();
    f.take(n).read_to_end(&mut v).ok()?;
    Some(v)
}

/// Tracks whose handler is `vide` in the file's `moov` box (found by walking the top-level
/// boxes, wherever `moov` lies).
fn mp4_video_tracks(f: &mut File) -> Option<usize> {
    let len = f.metadata().ok()?.len();
    let mut pos = 0u64;
    while pos + 8 <= len {
        f.seek(SeekFrom::Start(pos)).ok()?;
        let mut h = [0u8; 16];
        f.read_exact(&mut h[..8]).ok()?;
        let mut size = u32::from_be_bytes(h[..4].try_into().ok()?) as u64;
        let mut header = 8;
        if size == 1 {
            f.read_exact(&mut h[8..16]).ok()?;
            size = u64::from_be_bytes(h[8..16].try_into().ok()?);
            header = 16;
        } else if size == 0 {
            size = len - pos;
        }
        if size < header {
            return None;
        }
        if &h[4..8] == b"moov" {
            let body = size - header;
            if body > MAX_HEADER_BYTES {
                return None;
            }
            let mut moov = vec![0u8; body as usize];
            f.read_exact(&mut moov).ok()?;
            let traks = boxes(&moov).filter(|(t, _)| t == b"trak");
            return Some(
                traks
                    .filter(|(_, trak)| {
                        boxes(trak)
                            .filter(|(t, _)| t == b"mdia")
                            .flat_map(|(_, mdia)| boxes(mdia).filter(|(t, _)| t == b"hdlr").collect::<Vec<_>>())
                            .any(|(_, hdlr)| hdlr.get(8..12) == Some(b"vide"))
                    })
                    .count(),
            );
        }
        pos += size;
    }
    None
}

/// The child boxes of an ISO BMFF box body: (type, body).
fn boxes(b: &[u8]) -> impl Iterator<Item = ([u8; 4], &[u8])> {
    let mut pos = 0usize;
    std::iter::from_fn(move || {
        let h = b.get(pos..pos + 8)?;
        let mut size = u32::from_be_bytes(h[..4].try_into().ok()?) as usize;
        let mut header = 8;
        if size == 1 {
            size = u64::from_be_bytes(b.get(pos + 8..pos + 16)?.try_into().ok()?) as usize;
            header = 16;
        } else if size == 0 {
            size = b.len() - pos;
        }
        if size < header || pos + size > b.len() {
            return None;
        }
        let t: [u8; 4] = h[4..8].try_into().ok()?;
        let body = &b[pos + header..pos + size];
        pos += size;
        Some((t, body))
    })
}

/// An EBML variable-length integer at `b[0..]`: (value, length). `keep_marker` keeps the length
/// bits (element IDs are compared with them).
fn vint(b: &[u8], keep_marker: bool) -> Option<(u64, usize)> {
    let first = *b.first()?;
    let n = first.leading_zeros() as usize + 1;
    if n > 8 || b.len() < n {
        return None;
    }
    let mut v = if keep_marker { first as u64 } else { (first as u64) & (0xFF >> n) };
    for &x in &b[1..n] {
        v = (v << 8) | x as u64;
    }
    Some((v, n))
}

const EBML_SEGMENT: u64 = 0x1853_8067;
const EBML_TRACKS: u64 = 0x1654_AE6B;
const EBML_TRACK_ENTRY: u64 = 0xAE;
const EBML_TRACK_TYPE: u64 = 0x83;

/// Elements of an EBML body: (id, body); an unknown or overlong size runs to the end.
fn elements(b: &[u8]) -> impl Iterator<Item = (u64, &[u8])> {
    let mut pos = 0usize;
    std::iter::from_fn(move || {
        let (id, il) = vint(b.get(pos..)?, true)?;
        let (size, sl) = vint(b.get(pos + il..)?, false)?;
        let start = pos + il + sl;
        let unknown = size == (1u64 << (7 * sl)) - 1;
        let end = if unknown { b.len() } else { start.checked_add(size as usize)?.min(b.len()) };
        let body = b.get(start..end)?;
        pos = end;
        Some((id, body))
    })
}

/// TrackEntry elements with TrackType 1 (video) under Segment/Tracks.
fn matroska_video_tracks(head: &[u8]) -> usize {
    elements(head)
        .filter(|(id, _)| *id == EBML_SEGMENT)
        .flat_map(|(_, seg)| elements(seg).filter(|(id, _)| *id == EBML_TRACKS).collect::<Vec<_>>())
        .flat_map(|(_, tracks)| elements(tracks).filter(|(id, _)| *id == EBML_TRACK_ENTRY).collect::<Vec<_>>())
        .filter(|(_, entry)| elements(entry).any(|(id, body)| id == EBML_TRACK_TYPE && body == [1]))
        .count()
}

/// `strh` chunks of type `vids` in the AVI header.
fn avi_video_streams(head: &[u8]) -> usize {
    head.windows(12).filter(|w| &w[..4] == b"strh" && &w[8..12] == b"vids").count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ebml_vints_by_hand() {
        // 0x81 = 1 (one byte); 0x40 0x02 = 2 (two bytes); an ID keeps its marker: 0x1A45DFA3
        assert_eq!(vint(&[0x81], false), Some((1, 1)));
        assert_eq!(vint(&[0x40, 0x02], false), Some((2, 2)));
        assert_eq!(vint(&[0x1A, 0x45, 0xDF, 0xA3], true), Some((0x1A45_DFA3, 4)));
        assert_eq!(vint(&[0x00], false), None);
    }

    #[test]
    fn hand_built_matroska_and_mp4() {
        // Segment(unknown size) > Tracks > 2 × TrackEntry(TrackType 1), 1 × TrackEntry(type 2)
        let entry = |t: u8| vec![0xAE, 0x83, 0x83, 0x81, t];
        let mut tracks_body = Vec::new();
        for t in [1, 2, 1] {
            tracks_body.extend(entry(t));
        }
        let mut seg = vec![0x16, 0x54, 0xAE, 0x6B, 0x80 | tracks_body.len() as u8];
        seg.extend(&tracks_body);
        let mut file = vec![0x18, 0x53, 0x80, 0x67, 0x01, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF];
        file.extend(&seg);
        assert_eq!(matroska_video_tracks(&file), 2);
        // moov > trak > mdia > hdlr('vide')
        let bx = |t: &[u8], body: &[u8]| {
            let mut v = ((body.len() + 8) as u32).to_be_bytes().to_vec();
            v.extend(t);
            v.extend(body);
            v
        };
        let hdlr = |h: &[u8]| bx(b"hdlr", &[&[0u8; 8][..], h, &[0u8; 12]].concat());
        let trak = |h: &[u8]| bx(b"trak", &bx(b"mdia", &hdlr(h)));
        let moov_body = [trak(b"vide"), trak(b"soun"), trak(b"vide")].concat();
        assert_eq!(boxes(&moov_body).filter(|(t, _)| t == b"trak").count(), 3);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.mp4");
        std::fs::write(&p, [bx(b"ftyp", b"isom"), bx(b"mdat", &[0; 5]), bx(b"moov", &moov_body)].concat()).unwrap();
        assert_eq!(video_streams(&p), Some(2));
    }
}
