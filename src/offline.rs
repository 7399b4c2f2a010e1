//! Estimator-only runs (`ellitrack filter`, DESIGN.md §6): any linear model with bounded noise,
//! read from MODEL.toml, run over MEAS.csv, written to OUT.csv — so the estimator serves any
//! sensor, not only video. No OpenCV here.
//!
//! The state size n and output size m are read at run time and dispatched to the statically
//! sized filters (n ≤ [`MAX_N`], m ≤ [`MAX_M`]), so each step runs without heap allocation.

#![allow(non_snake_case)]

use crate::error::{Error, Result};
use crate::filter::{AnyFilter, FilterKind, LinearModel, StateFilter, StepStatus};
use crate::geometry::{Ellipsoid, SumCriterion};
use nalgebra::{SMatrix, SVector};
use serde::Deserialize;
use std::io::Write;
use std::path::Path;

pub const MAX_N: usize = 8;
pub const MAX_M: usize = 4;

/// MODEL.toml: x⁺ = A x + w, w ∈ E(process_centre, process_shape); y = C x + v, |vᵢ| ≤ σᵢ;
/// x₀ ∈ E(init_centre, init_shape). Matrices are nested arrays, row by row.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    pub a: Vec<Vec<f64>>,
    pub c: Vec<Vec<f64>>,
    pub process_shape: Vec<Vec<f64>>,
    #[serde(default)]
    pub process_centre: Option<Vec<f64>>,
    pub sigma: Vec<f64>,
    pub init_centre: Vec<f64>,
    pub init_shape: Vec<Vec<f64>>,
    /// Weight criterion of the predict step (set-membership): "volume" (default), "trace" or
    /// "position" (the area of the leading 2×2 block).
    #[serde(default)]
    pub predict_criterion: SumCriterion,
    /// Weight criterion of the strip update (set-membership): "volume" (default), "trace" or
    /// "position" (the area of the leading 2×2 block).
    #[serde(default)]
    pub update_criterion: SumCriterion,
}

/// One measurement row: step index and one optional value per output.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasRow {
    pub k: i64,
    pub y: Vec<Option<f64>>,
}

impl ModelFile {
    pub fn load(path: &Path) -> Result<ModelFile> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::input(&name, format!("cannot read: {e}")))?;
        let m: ModelFile = toml::from_str(&text).map_err(|e| Error::input(&name, e.message().to_string()))?;
        m.check(&name)?;
        Ok(m)
    }

    pub fn n(&self) -> usize {
        self.a.len()
    }
    pub fn m(&self) -> usize {
        self.c.len()
    }

    /// Dimensions and values, with messages that name the key.
    pub fn check(&self, name: &str) -> Result<()> {
        let bad = |msg: String| Error::input(name, msg);
        let (n, m) = (self.n(), self.m());
        if n == 0 || n > MAX_N {
            return Err(bad(format!("a must be n×n with 1 ≤ n ≤ {MAX_N}, got {n} rows")));
        }
        if m == 0 || m > MAX_M {
            return Err(bad(format!("c must be m×n with 1 ≤ m ≤ {MAX_M}, got {m} rows")));
        }
        let square = |key: &str, v: &Vec<Vec<f64>>| -> Result<()> {
            if v.len() != n || v.iter().any(|r| r.len() != n) {
                return Err(bad(format!("{key} must be {n}×{n} (the size of a)")));
            }
            Ok(())
        };
        square("a", &self.a)?;
        square("process_shape", &self.process_shape)?;
        square("init_shape", &self.init_shape)?;
        if self.c.iter().any(|r| r.len() != n) {
            return Err(bad(format!("c must be {m}×{n}: every row needs {n} entries")));
        }
        if self.sigma.len() != m {
            return Err(bad(format!("sigma must have {m} entries (one per row of c), got {}", self.sigma.len())));
        }
        if self.init_centre.len() != n {
            return Err(bad(format!("init_centre must have {n} entries, got {}", self.init_centre.len())));
        }
        if let Some(pc) = &self.process_centre {
            if pc.len() != n {
                return Err(bad(format!("process_centre must have {n} entries, got {}", pc.len())));
            }
        }
        let all = self
            .a
            .iter()
            .chain(&self.c)
            .chain(&self.process_shape)
            .chain(&self.init_shape)
            .flatten()
            .chain(&self.sigma)
            .chain(&self.init_centre)
            .chain(self.process_centre.iter().flatten());
        if all.into_iter().any(|v| !v.is_finite()) {
            return Err(bad("every number must be finite".into()));
        }
        if let Some(s) = self.sigma.iter().find(|s| **s <= 0.0) {
            return Err(bad(format!("every sigma must be positive, got {s}")));
        }
        Ok(())
    }

    fn matrices<const N: usize, const M: usize>(&self, name: &str) -> Result<(LinearModel<N, M>, Ellipsoid<N>)> {
        let mat = |v: &Vec<Vec<f64>>| SMatrix::<f64, N, N>::from_fn(|i, j| v[i][j]);
        let model = LinearModel {
            A: mat(&self.a),
            C: SMatrix::<f64, M, N>::from_fn(|i, j| self.c[i][j]),
            Q: mat(&self.process_shape),
            w_centre: match &self.process_centre {
                Some(pc) => SVector::from_fn(|i, _| pc[i]),
                None => SVector::zeros(),
            },
            sigma: SVector::from_fn(|i, _| self.sigma[i]),
        };
        model.validate().map_err(|e| Error::input(name, e.to_string()))?;
        let init = Ellipsoid::new(SVector::from_fn(|i, _| self.init_centre[i]), mat(&self.init_shape));
        if init.mahalanobis2(&init.centre).is_err()
            || (init.shape - init.shape.transpose()).abs().max() > 1e-9 * init.shape.abs().max()
        {
            return Err(Error::input(name, "init_shape must be symmetric positive definite"));
        }
        Ok((model, init))
    }
}

/// MEAS.csv read row by row (header `k,y0,…,y{m-1}`; an empty value is a missing measurement),
/// so a long file is never held in memory. Each item is a row or the first error, naming its line.
pub struct MeasReader {
    rdr: csv::Reader<std::fs::File>,
    name: String,
    m: usize,
    line: usize,
    last: Option<i64>,
    done: bool,
}

impl MeasReader {
    pub fn open(path: &Path, m: usize) -> Result<Self> {
        let name = path.display().to_string();
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| Error::input(&name, format!("cannot read: {e}")))?;
        let headers = rdr.headers().map_err(|e| Error::input(&name, e.to_string()))?.clone();
        let expected: Vec<String> = std::iter::once("k".to_string()).chain((0..m).map(|i| format!("y{i}"))).collect();
        let got: Vec<&str> = headers.iter().collect();
        if got != expected {
            return Err(Error::input(
                &name,
                format!(
                    "header must be {:?} for a model with {m} outputs, got {:?}",
                    expected.join(","),
                    got.join(",")
                ),
            ));
        }
        Ok(Self { rdr, name, m, line: 1, last: None, done: false })
    }

    fn parse(&mut self, rec: csv::StringRecord) -> Result<MeasRow> {
        let (name, m, line) = (&self.name, self.m, self.line);
        if rec.len() != m + 1 {
            return Err(Error::input(name, format!("line {line}: expected {} values, got {}", m + 1, rec.len())));
        }
        let k: i64 = rec[0]
            .parse()
            .map_err(|_| Error::input(name, format!("line {line}: k {:?} is not an integer", &rec[0])))?;
        if let Some(l) = self.last {
            if k <= l {
                return Err(Error::input(name, format!("line {line}: k must increase (k = {k} after {l})")));
            }
        }
        self.last = Some(k);
        let mut y = Vec::with_capacity(m);
        for j in 0..m {
            let s = &rec[j + 1];
            if s.is_empty() {
                y.push(None);
            } else {
                let v: f64 =
                    s.parse().map_err(|_| Error::input(name, format!("line {line}: y{j} {s:?} is not a number")))?;
                if !v.is_finite() {
                    return Err(Error::input(
                        name,
                        format!("line {line}: y{j} is {v}; leave it empty for a missing value"),
                    ));
                }
                y.push(Some(v));
            }
        }
        Ok(MeasRow { k, y })
    }
}

impl Iterator for MeasReader {
    type Item = Result<MeasRow>;

    fn next(&mut self) -> Option<Result<MeasRow>> {
        if self.done {
            return None;
        }
        let mut rec = csv::StringRecord::new();
        self.line += 1;
        let item = match self.rdr.read_record(&mut rec) {
            Ok(true) => self.parse(rec),
            Ok(false) if self.last.is_none() => Err(Error::input(&self.name, "no measurement rows")),
            Ok(false) => {
                self.done = true;
                return None;
            }
            Err(e) => Err(Error::input(&self.name, format!("line {}: {e}", self.line))),
        };
        self.done = item.is_err();
        Some(item)
    }
}

/// Reads all of MEAS.csv (see [`MeasReader`]).
pub fn read_measurements(path: &Path, m: usize) -> Result<Vec<MeasRow>> {
    MeasReader::open(path, m)?.collect()
}

/// One output row: the set after the update at step k.
#[derive(Debug, Clone, PartialEq)]
pub struct OutRow {
    pub k: i64,
    pub status: &'static str,
    pub centre: Vec<f64>,
    /// Upper triangle of the shape matrix, row-major.
    pub upper: Vec<f64>,
}

/// Runs the chosen filter over the measurements.
pub fn run(model: &ModelFile, meas: &[MeasRow], kind: FilterKind, name: &str) -> Result<Vec<OutRow>> {
    let mut out = Vec::with_capacity(meas.len());
    run_streaming(model, meas.iter().cloned().map(Ok), kind, name, &mut |r| {
        out.push(r.clone());
        Ok(())
    })?;
    Ok(out)
}

/// Runs the chosen filter over measurements as they come, handing each output row to `sink`
/// (nothing is kept per row).
pub fn run_streaming(
    model: &ModelFile,
    meas: impl Iterator<Item = Result<MeasRow>>,
    kind: FilterKind,
    name: &str,
    sink: &mut dyn FnMut(&OutRow) -> Result<()>,
) -> Result<()> {
    macro_rules! dispatch {
        ($($n:literal),*; $($m:literal),*) => {
            dispatch!(@n [$($n),*] [$($m),*])
        };
        (@n [$($n:literal),*] $ms:tt) => {
            match model.n() {
                $( $n => dispatch!(@m $n $ms), )*
                n => Err(Error::input(name, format!("state size {n} is not supported (1…{MAX_N})"))),
            }
        };
        (@m $n:literal [$($m:literal),*]) => {
            match model.m() {
                $( $m => run_sized::<$n, $m>(model, meas, kind, name, sink), )*
                m => Err(Error::input(name, format!("output size {m} is not supported (1…{MAX_M})"))),
            }
        };
    }
    dispatch!(1, 2, 3, 4, 5, 6, 7, 8; 1, 2, 3, 4)
}

fn run_sized<const N: usize, const M: usize>(
    model: &ModelFile,
    meas: impl Iterator<Item = Result<MeasRow>>,
    kind: FilterKind,
    name: &str,
    sink: &mut dyn FnMut(&OutRow) -> Result<()>,
) -> Result<()> {
    let (lm, init) = model.matrices::<N, M>(name)?;
    let mut filter = AnyFilter::new(kind, lm).with_criteria(model.predict_criterion, model.update_criterion);
    if let AnyFilter::Kalman(k) = &mut filter {
        // The whole state's 99% region (the tracker reports the position's, two degrees).
        k.region_scale = crate::filter::kalman::chi2_99(N);
    }
    let mut est = filter.initial(&init);
    let mut prev_k: Option<i64> = None;
    for row in meas {
        let row = row?;
        let at = |e: crate::filter::FilterError| Error::input(name, format!("step k = {}: {e}", row.k));
        if let Some(pk) = prev_k {
            for _ in pk..row.k {
                est = filter.predict(&est).map_err(at)?;
            }
        }
        prev_k = Some(row.k);
        let mut z: [Option<f64>; M] = [None; M];
        for (slot, v) in z.iter_mut().zip(&row.y) {
            *slot = *v;
        }
        est = if z.iter().any(|v| v.is_some()) {
            filter.update(&est, &z).map_err(at)?
        } else {
            crate::filter::Estimate { status: StepStatus::Coast, ..est }
        };
        let region = filter.region(&est);
        let mut upper = Vec::with_capacity(N * (N + 1) / 2);
        for i in 0..N {
            for j in i..N {
                upper.push(region.shape[(i, j)]);
            }
        }
        sink(&OutRow {
            k: row.k,
            status: match est.status {
                StepStatus::Update => "update",
                StepStatus::Coast => "coast",
                StepStatus::Outlier => "outlier",
            },
            centre: region.centre.iter().copied().collect(),
            upper,
        })?;
    }
    Ok(())
}

/// Writes the rows as OUT.csv text (`k,status,x0,…,p00,p01,…`) at full precision: `{}` prints
/// the shortest decimal that reads back as the same f64, so nothing is lost.
pub fn write_rows<W: Write>(w: &mut W, n: usize, rows: &[OutRow]) -> std::io::Result<()> {
    write_header(w, n)?;
    rows.iter().try_for_each(|r| write_row(w, r))
}

/// OUT.csv's header for a state of size `n`.
pub fn write_header<W: Write>(w: &mut W, n: usize) -> std::io::Result<()> {
    let mut header: Vec<String> = vec!["k".into(), "status".into()];
    header.extend((0..n).map(|i| format!("x{i}")));
    for i in 0..n {
        for j in i..n {
            header.push(format!("p{i}{j}"));
        }
    }
    writeln!(w, "{}", header.join(","))
}

/// One OUT.csv row.
pub fn write_row<W: Write>(w: &mut W, r: &OutRow) -> std::io::Result<()> {
    write!(w, "{},{}", r.k, r.status)?;
    for v in r.centre.iter().chain(&r.upper) {
        write!(w, ",{v}")?;
    }
    writeln!(w)
}

/// `filter`: MEAS.csv streamed through the filter into OUT.csv (atomically; `-` or `None` is
/// standard output), one row at a time.
pub fn filter_file(model_path: &Path, meas_path: &Path, out: Option<&Path>, kind: FilterKind) -> Result<()> {
    let model = ModelFile::load(model_path)?;
    let meas = MeasReader::open(meas_path, model.m())?;
    let target = out.unwrap_or(Path::new("-"));
    let name = target.display().to_string();
    let io = |e: std::io::Error| match e.kind() {
        std::io::ErrorKind::BrokenPipe => Error::Io(e),
        _ => Error::output(&name, e.to_string()),
    };
    let mut f = crate::io::output::AtomicFile::create(target).map_err(io)?;
    write_header(&mut f, model.n()).map_err(io)?;
    run_streaming(&model, meas, kind, &model_path.display().to_string(), &mut |r| write_row(&mut f, r).map_err(io))?;
    f.commit().map_err(io)
}

/// Writes OUT.csv atomically.
pub fn write_output(path: &Path, n: usize, rows: &[OutRow]) -> Result<()> {
    let name = path.display().to_string();
    let io = |e: std::io::Error| Error::output(&name, e.to_string());
    let mut f = crate::io::output::AtomicFile::create(path).map_err(io)?;
    write_rows(&mut f, n, rows).map_err(io)?;
    f.commit().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_model() -> ModelFile {
        toml::from_str(
            r#"
            a = [[1.0, 0.1], [0.0, 1.0]]
            c = [[1.0, 1.0]]
            process_shape = [[0.0001, 0.0], [0.0, 0.01]]
            sigma = [0.5]
            init_centre = [0.0, 0.0]
            init_shape = [[4.0, 0.0], [0.0, 4.0]]
            "#,
        )
        .unwrap()
    }

    #[test]
    fn model_dimensions_are_checked_by_name() {
        let mut m = paper_model();
        m.check("m.toml").unwrap();
        m.sigma = vec![0.5, 0.5];
        let e = m.check("m.toml").unwrap_err().to_string();
        assert!(e.contains("sigma must have 1"), "{e}");
        let mut m = paper_model();
        m.c = vec![vec![1.0]];
        assert!(m.check("m.toml").unwrap_err().to_string().contains("c must be 1×2"));
    }

    #[test]
    fn gaps_predict_several_steps_and_empty_rows_coast() {
        let m = paper_model();
        let meas = vec![
            MeasRow { k: 0, y: vec![Some(0.1)] },
            MeasRow { k: 1, y: vec![None] },
            MeasRow { k: 4, y: vec![Some(0.3)] },
        ];
        let out = run(&m, &meas, FilterKind::SetMembership, "m").unwrap();
        assert_eq!(out.iter().map(|r| r.k).collect::<Vec<_>>(), vec![0, 1, 4]);
        assert_eq!(out[1].status, "coast");
        assert_eq!(out[0].upper.len(), 3);
    }
}
