//! Ellipsoids E(c, P) = {x : (x−c)ᵀ P⁻¹ (x−c) ≤ 1} and the outer-bounding operations of
//! set-membership estimation (DESIGN.md §3).
//!
//! | symbol | here | meaning |
//! |---|---|---|
//! | c, P | `centre`, `shape` | centre and shape matrix (symmetric, positive definite) |
//! | p | weight of the Minkowski sum | E₁ ⊕ E₂ ⊆ E(c₁+c₂, (1+1/p)P₁ + (1+p)P₂) |
//! | h, y, σ | one strip | {x : |y − hᵀx| ≤ σ} |
//! | q | weight of the strip update | Fogel & Huang (1982), Schweppe (1968) |
//!
//! Every operation returns an ellipsoid that contains the exact set (the Minkowski sum, the
//! intersection with a strip); the weights make it as small as possible by volume or by trace.
//! Shapes are kept symmetric and positive definite by construction (Joseph-like form) and checked
//! by Cholesky; a failed decomposition is an error, never a panic.

#![allow(non_snake_case)]

use nalgebra::{Cholesky, Matrix2, SMatrix, SVector, Vector2};

/// What is minimised when a weight is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SumCriterion {
    /// Sum of squared semi-axes. Weighs axes by their units, so mixed px and px/s is arbitrary.
    Trace,
    /// Volume (determinant): independent of units; the default.
    #[default]
    Volume,
    /// Area of the position ellipse, the leading 2×2 block (the set drawn and scored): the
    /// volume criterion of the projection onto the first two coordinates. For a strip whose
    /// normal lies outside them, and in fewer than three dimensions, the volume criterion.
    Position,
}

/// Why a geometric operation could not be carried out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    #[error("shape matrix is not positive definite ({0})")]
    NotPositiveDefinite(&'static str),
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
}

/// Result of intersecting an ellipsoid with a strip.
#[derive(Debug, Clone, PartialEq)]
pub enum StripOutcome<const N: usize> {
    /// The strip cuts the set; the outer ellipsoid of the intersection.
    Cut(Ellipsoid<N>),
    /// The strip contains the whole set (or the optimal weight is zero): nothing changes.
    Unchanged,
    /// The strip misses the set: the measurement contradicts the bounds.
    Miss,
}

/// An ellipsoid E(c, P) in N dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid<const N: usize> {
    pub centre: SVector<f64, N>,
    pub shape: SMatrix<f64, N, N>,
}

/// Smallest half-width a trimmed strip is given, relative to the set's extent along h, so that
/// a strip touching the set at one point still gives a finite weight.
const MIN_TRIMMED_RATIO: f64 = 1e-9;

impl<const N: usize> Ellipsoid<N> {
    pub fn new(centre: SVector<f64, N>, shape: SMatrix<f64, N, N>) -> Self {
        Self { centre, shape }
    }

    /// The ellipsoid that contains the axis-aligned box `centre ± half_widths`:
    /// diag(N · halfwidth²) (the box's corners lie on its boundary).
    pub fn from_box(centre: SVector<f64, N>, half_widths: SVector<f64, N>) -> Self {
        let n = N as f64;
        Self::new(centre, SMatrix::from_diagonal(&half_widths.map(|h| n * h * h)))
    }

    fn cholesky(&self) -> Result<Cholesky<f64, nalgebra::Const<N>>, GeometryError> {
        if !self.shape.iter().all(|v| v.is_finite()) || !self.centre.iter().all(|v| v.is_finite()) {
            return Err(GeometryError::NonFinite("ellipsoid"));
        }
        Cholesky::new(self.shape).ok_or(GeometryError::NotPositiveDefinite("ellipsoid"))
    }

    fn check_finite(&self, what: &'static str) -> Result<(), GeometryError> {
        if self.shape.iter().chain(self.centre.iter()).all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(GeometryError::NonFinite(what))
        }
    }

    /// (x−c)ᵀ P⁻¹ (x−c): ≤ 1 exactly for the points of the set.
    pub fn mahalanobis2(&self, x: &SVector<f64, N>) -> Result<f64, GeometryError> {
        let d = x - self.centre;
        let chol = self.cholesky()?;
        Ok(d.dot(&chol.solve(&d)))
    }

    /// True when `x` lies in the set, allowing a relative slack `tol` for rounding.
    pub fn contains(&self, x: &SVector<f64, N>, tol: f64) -> bool {
        self.mahalanobis2(x).map(|m| m <= 1.0 + tol).unwrap_or(false)
    }

    /// A·E = E(Ac, APAᵀ): exact for any linear map (projection included).
    pub fn map<const M: usize>(&self, A: &SMatrix<f64, M, N>) -> Ellipsoid<M> {
        Ellipsoid::new(A * self.centre, symmetrise(A * self.shape * A.transpose()))
    }

    /// The shadow on coordinates `i, j` (e.g. the position part of a state ellipsoid); exact.
    pub fn project2(&self, i: usize, j: usize) -> Ellipse2 {
        Ellipse2 {
            centre: Vector2::new(self.centre[i], self.centre[j]),
            shape: Matrix2::new(self.shape[(i, i)], self.shape[(i, j)], self.shape[(j, i)], self.shape[(j, j)]),
        }
    }

    /// Half-width of the set along direction h: max over the set of |hᵀ(x−c)| = √(hᵀPh).
    pub fn extent_along(&self, h: &SVector<f64, N>) -> f64 {
        h.dot(&(self.shape * h)).max(0.0).sqrt()
    }

    /// Outer ellipsoid of the Minkowski sum E(c, P) ⊕ E(0, Q), Q positive semidefinite
    /// (Schweppe 1968; Chernousko 1994; Kurzhanski & Vályi 1997):
    /// E(c, (1+1/p)P + (1+p)Q) for the weight p that minimises trace or volume.
    pub fn minkowski_sum(
        &self,
        Q: &SMatrix<f64, N, N>,
        criterion: SumCriterion,
    ) -> Result<Ellipsoid<N>, GeometryError> {
        let p = minkowski_weight(&self.shape, Q, criterion)?;
        let shape = match p {
            None => self.shape,
            Some(p) => symmetrise(self.shape * (1.0 + 1.0 / p) + Q * (1.0 + p)),
        };
        // (1+1/p)P + (1+p)Q is positive definite whenever P is; only overflow can spoil it.
        let out = Ellipsoid::new(self.centre, shape);
        out.check_finite("Minkowski sum")?;
        Ok(out)
    }

    /// Outer ellipsoid of E ∩ {x : |y − hᵀx| ≤ σ} (DESIGN.md §3, Fogel & Huang 1982).
    ///
    /// The strip is first trimmed to the set's extent along h, which keeps one-sided cuts tight;
    /// with `Volume` the result is then the minimum-volume ellipsoid of the intersection.
    pub fn intersect_strip(
        &self,
        h: &SVector<f64, N>,
        y: f64,
        sigma: f64,
        criterion: SumCriterion,
    ) -> Result<StripOutcome<N>, GeometryError> {
        if !y.is_finite() || !sigma.is_finite() || sigma < 0.0 {
            return Err(GeometryError::NonFinite("strip"));
        }
        let Ph = self.shape * h;
        let s2 = h.dot(&Ph);
        if s2.is_nan() || s2 <= 0.0 {
            return Err(GeometryError::NotPositiveDefinite("extent along the strip normal"));
        }
        let s = s2.sqrt();
        let hc = h.dot(&self.centre);
        // Trim [y−σ, y+σ] to the set's extent [hᵀc − s, hᵀc + s].
        let lo = (y - sigma).max(hc - s);
        let hi = (y + sigma).min(hc + s);
        if lo > hi {
            return Ok(StripOutcome::Miss);
        }
        let y_t = 0.5 * (lo + hi);
        let sigma_t = (0.5 * (hi - lo)).max(MIN_TRIMMED_RATIO * s);
        if N == 1 {
            // In one dimension E ∩ strip is the trimmed interval itself (the weight's optimum is
            // q → ∞), so return it exactly.
            if sigma_t >= s * (1.0 - 1e-12) {
                return Ok(StripOutcome::Unchanged);
            }
            let hn = h[0];
            let mut out = *self;
            out.centre[0] = y_t / hn;
            out.shape[(0, 0)] = (sigma_t / hn).powi(2);
            return Ok(StripOutcome::Cut(out));
        }
        let e = y_t - hc;
        let sig2 = sigma_t * sigma_t;
        let g = s2 / sig2;
        let eps2 = e * e / sig2;
        let n = N as f64;
        // The position block of the update depends only on the position block of P when h lies
        // in the position coordinates: its area is the two-dimensional volume criterion's.
        let in_position = N > 2 && h.iter().skip(2).all(|v| *v == 0.0);
        let q = match criterion {
            SumCriterion::Position if in_position => volume_strip_weight(2.0, g, eps2),
            SumCriterion::Volume | SumCriterion::Position => volume_strip_weight(n, g, eps2),
            SumCriterion::Trace => {
                let t = self.shape.trace();
                let r = Ph.norm_squared() / sig2;
                trace_strip_weight(g, eps2, t, r)
            }
        };
        let Some(q) = q else {
            return Ok(StripOutcome::Unchanged);
        };
        Ok(StripOutcome::Cut(self.strip_update(h, &Ph, s2, e, sig2, q)?))
    }

    /// The strip update for a given weight q > 0, in Joseph-like form:
    /// P⁺ = β[(I−Khᵀ)P(I−Khᵀ)ᵀ + (σ²/q)KKᵀ], K = qPh/(qs² + σ²), c⁺ = c + Ke,
    /// β = 1 + q − qe²/(σ² + qs²).
    fn strip_update(
        &self,
        h: &SVector<f64, N>,
        Ph: &SVector<f64, N>,
        s2: f64,
        e: f64,
        sig2: f64,
        q: f64,
    ) -> Result<Ellipsoid<N>, GeometryError> {
        let denom = sig2 + q * s2;
        let K = Ph * (q / denom);
        let beta = 1.0 + q - q * e * e / denom;
        if beta.is_nan() || beta <= 0.0 || !beta.is_finite() {
            return Err(GeometryError::NotPositiveDefinite("strip update scale"));
        }
        let IKh = SMatrix::<f64, N, N>::identity() - K * h.transpose();
        let shape = symmetrise((IKh * self.shape * IKh.transpose() + K * K.transpose() * (sig2 / q)) * beta);
        // Positive definite by construction: a congruence of P by the invertible I − Khᵀ
        // (hᵀK = qs²/(σ² + qs²) < 1) plus a PSD term, times β > 0. Only overflow can spoil it.
        let out = Ellipsoid::new(self.centre + K * e, shape);
        out.check_finite("strip update")?;
        Ok(out)
    }

    /// Update with the strip for a given weight q ≥ 0 (no trimming); for tests and scans.
    pub fn intersect_strip_with_weight(
        &self,
        h: &SVector<f64, N>,
        y: f64,
        sigma: f64,
        q: f64,
    ) -> Result<Ellipsoid<N>, GeometryError> {
        if q <= 0.0 {
            return Ok(*self);
        }
        let Ph = self.shape * h;
        let s2 = h.dot(&Ph);
        self.strip_update(h, &Ph, s2, y - h.dot(&self.centre), sigma * sigma, q)
    }

    /// log det P (volume up to a constant), or an error when P is not positive definite.
    pub fn log_volume(&self) -> Result<f64, GeometryError> {
        let chol = self.cholesky()?;
        Ok(2.0 * chol.l_dirty().diagonal().iter().map(|d| d.ln()).sum::<f64>())
    }
}

/// The Minkowski weight p, or `None` when Q is zero (the sum is the first set itself).
pub fn minkowski_weight<const N: usize>(
    P: &SMatrix<f64, N, N>,
    Q: &SMatrix<f64, N, N>,
    criterion: SumCriterion,
) -> Result<Option<f64>, GeometryError> {
    let tq = Q.trace();
    if !(tq.is_finite() && P.trace().is_finite()) {
        return Err(GeometryError::NonFinite("Minkowski sum"));
    }
    if tq <= 0.0 {
        return Ok(None);
    }
    let p_trace = (P.trace() / tq).sqrt();
    match criterion {
        SumCriterion::Trace => Ok(Some(p_trace)),
        SumCriterion::Position if N > 2 => {
            let block = |M: &SMatrix<f64, N, N>| Matrix2::new(M[(0, 0)], M[(0, 1)], M[(1, 0)], M[(1, 1)]);
            match minkowski_weight(&block(P), &block(Q), SumCriterion::Volume)? {
                Some(p) => Ok(Some(p)),
                // No process noise on the position: weigh by the whole set.
                None => minkowski_weight(P, Q, SumCriterion::Volume),
            }
        }
        SumCriterion::Volume | SumCriterion::Position => {
            // ν = eigenvalues of P⁻¹Q, from the symmetric L⁻¹QL⁻ᵀ (P = LLᵀ). Not from power
            // sums of P⁻¹Q (Newton's identities, as this once did): after a deep cut leaves the
            // set a sliver, P is ill-conditioned, the sums cancel, and the root came out 1e59
            // instead of 0.35 — an outer bound still, but one that blew the set up by 60 orders
            // of magnitude until it lost positive definiteness.
            let L = nalgebra::Cholesky::new(*P).ok_or(GeometryError::NotPositiveDefinite("predicted set"))?.l();
            let Li = L.try_inverse().ok_or(GeometryError::NotPositiveDefinite("predicted set"))?;
            let nu = sym_eigenvalues(&symmetrise(Li * Q * Li.transpose())).map(|v| v.max(0.0));
            Ok(volume_minkowski_weight(N as f64, nu.as_slice()))
        }
    }
}

/// Unique positive root of p(p+1) Σ νᵢ/(1+pνᵢ) = n (the volume-optimal Minkowski weight).
/// The left side increases from 0 to ∞ in p, so bracketing and bisection in log p is safe.
pub fn volume_minkowski_weight(n: f64, nu: &[f64]) -> Option<f64> {
    if nu.iter().all(|&v| v <= 0.0) {
        return None;
    }
    // f(p) = p(p+1)·S(p) − n with S = Σ ν/(1+pν); f' = (2p+1)·S − p(p+1)·Σ ν²/(1+pν)².
    let eval = |p: f64| {
        let (mut s, mut s2) = (0.0, 0.0);
        for &v in nu {
            let t = v / (1.0 + p * v);
            s += t;
            s2 += t * t;
        }
        (p * (p + 1.0) * s - n, (2.0 * p + 1.0) * s - p * (p + 1.0) * s2)
    };
    let mean = nu.iter().sum::<f64>() / nu.len() as f64;
    positive_root_increasing(eval, 1.0 / mean.sqrt())
}

/// The root in p > 0 of a function that is negative below it and positive above (as both
/// volume-weight conditions are), given `eval(p) = (f, f′)` and a first guess: bracketed by
/// factors of 4 from the guess, then Newton's method kept inside the bracket (bisection in
/// log p when a step would leave it). The weight only needs ~1e-10 relative accuracy: any p > 0
/// gives a valid bound.
fn positive_root_increasing(eval: impl Fn(f64) -> (f64, f64), guess: f64) -> Option<f64> {
    // The bracket [lo, hi] starts open (0, ∞) and closes as Newton's iterates fall on either side;
    // a step that would leave it becomes ×4, ÷4 or the geometric mean instead.
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    let mut p = guess.clamp(1e-12, 1e12);
    for _ in 0..200 {
        let (f, df) = eval(p);
        if !f.is_finite() {
            break;
        }
        if f < 0.0 {
            lo = p;
        } else {
            hi = p;
        }
        let step = f / df;
        if df > 0.0 && step.abs() <= 1e-10 * p {
            return Some(p - step);
        }
        let newton = p - step;
        p = if df > 0.0 && newton > lo && newton < hi {
            newton
        } else if hi.is_infinite() {
            p * 4.0
        } else if lo == 0.0 {
            p * 0.25
        } else {
            (lo * hi).sqrt()
        };
        if hi.is_finite() && lo > 0.0 && hi / lo - 1.0 < 1e-12 {
            return Some(p);
        }
        if !(1e-200..=1e200).contains(&p) {
            break;
        }
    }
    (p.is_finite() && p > 0.0).then_some(p)
}

/// Minimum-volume strip weight (DESIGN.md §3): q = 0 (`None`) if n(1−ε²) ≥ g, else the positive
/// root of (n−1)g²q² + g(2n−1−g+ε²)q + n(1−ε²) − g = 0, by the cancellation-free formula.
pub fn volume_strip_weight(n: f64, g: f64, eps2: f64) -> Option<f64> {
    let c0 = n * (1.0 - eps2) - g;
    if c0 >= 0.0 {
        return None;
    }
    let a = (n - 1.0) * g * g;
    let b = g * (2.0 * n - 1.0 - g + eps2);
    let disc = (b * b - 4.0 * a * c0).max(0.0).sqrt();
    // a ≥ 0 and c0 < 0, so exactly one root is positive.
    let q = if b >= 0.0 { -2.0 * c0 / (b + disc) } else { (-b + disc) / (2.0 * a) };
    (q.is_finite() && q > 0.0).then_some(q)
}

/// Minimum-trace strip weight: the positive root of
/// k g² q³ + 3 k g q² + [3gt − 2r − gr − ε²(gt − 2r)] q + t(1−ε²) − r = 0, k = gt − r;
/// `None` (q = 0) when there is none.
pub fn trace_strip_weight(g: f64, eps2: f64, t: f64, r: f64) -> Option<f64> {
    let k = (g * t - r).max(0.0);
    let c1 = 3.0 * g * t - 2.0 * r - g * r - eps2 * (g * t - 2.0 * r);
    let c0 = t * (1.0 - eps2) - r;
    let f = |q: f64| ((k * g * g * q + 3.0 * k * g) * q + c1) * q + c0;
    if c0 >= 0.0 {
        return None;
    }
    let mut hi = 1.0;
    while f(hi) < 0.0 {
        hi *= 2.0;
        if hi > 1e300 {
            return None;
        }
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * hi {
            break;
        }
    }
    Some(0.5 * (lo + hi))
}

/// (M + Mᵀ)/2.
pub fn symmetrise<const N: usize>(M: SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (M + M.transpose()) * 0.5
}

/// Eigenvalues of a symmetric matrix, ascending, by cyclic Jacobi rotations.
///
/// nalgebra's `SymmetricEigen` cannot be named for a generic `Const<N>` without typenum bounds
/// on every caller, and the sizes here are tiny (N ≤ 8), where Jacobi is exact and allocation-free.
pub fn sym_eigenvalues<const N: usize>(M: &SMatrix<f64, N, N>) -> SVector<f64, N> {
    let mut a = symmetrise(*M);
    for _sweep in 0..64 {
        let mut off = 0.0;
        for j in 1..N {
            for i in 0..j {
                off += a[(i, j)] * a[(i, j)];
            }
        }
        let diag: f64 = (0..N).map(|i| a[(i, i)] * a[(i, i)]).sum();
        if off <= 1e-31 * diag.max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..N {
            for q in (p + 1)..N {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..N {
                    let akp = a[(k, p)];
                    let akq = a[(k, q)];
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..N {
                    let apk = a[(p, k)];
                    let aqk = a[(q, k)];
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
            }
        }
    }
    let mut ev = a.diagonal();
    ev.as_mut_slice().sort_by(|x, y| x.total_cmp(y));
    ev
}

/// Steps per side of the grid [`Ellipse2::within_box`] searches the pencil's weights on.
const PENCIL_GRID: usize = 12;
/// The pattern search's last step on the weights.
const PENCIL_MIN_STEP: f64 = 1e-4;
/// Relative inflation of the joint cut's shape (as the filter's `numeric_margin`).
const PENCIL_MARGIN: f64 = 1e-9;

/// A planar ellipse E(c, S) = {p : (p−c)ᵀ S⁻¹ (p−c) ≤ 1}, e.g. a position shadow in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse2 {
    pub centre: Vector2<f64>,
    pub shape: Matrix2<f64>,
}

impl Ellipse2 {
    /// Semi-axes (major, minor) and the angle of the major axis in radians from +x
    /// (towards +y, i.e. clockwise on screen in image coordinates).
    pub fn axes(&self) -> (f64, f64, f64) {
        let (a, b, d) = (self.shape[(0, 0)], self.shape[(0, 1)], self.shape[(1, 1)]);
        let mean = 0.5 * (a + d);
        let rad = (0.25 * (a - d) * (a - d) + b * b).sqrt();
        let l1 = (mean + rad).max(0.0);
        let l2 = (mean - rad).max(0.0);
        let angle = 0.5 * (2.0 * b).atan2(a - d);
        (l1.sqrt(), l2.sqrt(), angle)
    }

    /// Area π·√det S.
    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.shape.determinant().max(0.0).sqrt()
    }

    /// (p−c)ᵀ S⁻¹ (p−c), or ∞ when S is singular.
    pub fn mahalanobis2(&self, p: &Vector2<f64>) -> f64 {
        let d = p - self.centre;
        match self.shape.try_inverse() {
            Some(si) => d.dot(&(si * d)),
            None => f64::INFINITY,
        }
    }

    /// Distance in pixels from `p` to the ellipse along the ray from the centre (0 inside):
    /// |p−c|·(1 − 1/√m) for m = mahalanobis2 > 1.
    pub fn radial_distance_outside(&self, p: &Vector2<f64>) -> f64 {
        let m = self.mahalanobis2(p);
        if m <= 1.0 {
            0.0
        } else {
            (p - self.centre).norm() * (1.0 - 1.0 / m.sqrt())
        }
    }

    /// Image of the ellipse under an affine map (exact).
    pub fn transformed(&self, f: &super::Affine2) -> Ellipse2 {
        Ellipse2 { centre: f.apply(&self.centre), shape: symmetrise(f.m * self.shape * f.m.transpose()) }
    }

    /// An ellipse holding this ellipse's intersection with the axis-aligned box `z ± half` (a
    /// position set cut by the strips of one measurement at once), never larger than this one:
    /// the least-area member found of the pencil
    /// {p : λ₀·(p−c)ᵀS⁻¹(p−c) + λ₁·((pₓ−zₓ)/a)² + λ₂·((p_y−z_y)/b)² ≤ 1}, λ on the simplex. Every
    /// member holds the intersection (at a point of it each term is at most its λ), and λ₀ = 1 is
    /// this ellipse. Cutting by the two strips one after the other, as the filter's update does,
    /// loses up to √2 along the first strip's axis (the first cut's outer ellipse grows along the
    /// other axis); the joint cut does not. `None` for a singular ellipse, a box without width, or
    /// a box clear of the ellipse's extent (an empty intersection).
    pub fn within_box(&self, z: &Vector2<f64>, half: &Vector2<f64>) -> Option<Ellipse2> {
        let finite = |m: &[f64]| m.iter().all(|v| v.is_finite());
        if !(finite(self.shape.as_slice())
            && finite(self.centre.as_slice())
            && finite(z.as_slice())
            && finite(half.as_slice()))
        {
            return None;
        }
        let si = self.shape.try_inverse().filter(|si| finite(si.as_slice()))?;
        if half.x <= 0.0 || half.y <= 0.0 {
            return None;
        }
        // The box trimmed, axis by axis, to the extent of the ellipse within the other axis's
        // range: the same intersection, and a strip no wider than it gives tighter members (as
        // the filter's strips are trimmed to the set).
        let (mut lo, mut hi) = (z - half, z + half);
        for _ in 0..2 {
            for i in 0..2 {
                let (a, b) = self.extent_within(i, lo[1 - i], hi[1 - i])?;
                lo[i] = lo[i].max(a);
                hi[i] = hi[i].min(b);
                if hi[i] <= lo[i] {
                    return None;
                }
            }
        }
        let (z, half) = (&((lo + hi) * 0.5), (hi - lo) * 0.5);
        // Coordinates about z, so the pencil's constants stay small.
        let c = self.centre - z;
        let (wx, wy, kc) = (1.0 / (half.x * half.x), 1.0 / (half.y * half.y), c.dot(&(si * c)));
        let member = |l1: f64, l2: f64| -> Option<(f64, Vector2<f64>, Matrix2<f64>)> {
            let l0 = 1.0 - l1 - l2;
            if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                return None;
            }
            let m = si * l0 + Matrix2::new(l1 * wx, 0.0, 0.0, l2 * wy);
            let det = m.determinant();
            if det.is_nan() || det <= 0.0 {
                return None;
            }
            let mi = m.try_inverse()?;
            let g = si * c * l0;
            let centre = mi * g;
            // (p−m)ᵀM(p−m) ≤ 1 − k + gᵀM⁻¹g: r ≤ 0 is an empty intersection.
            let r = 1.0 - l0 * kc + g.dot(&centre);
            (r > 0.0 && r.is_finite()).then(|| (std::f64::consts::PI * r / det.sqrt(), centre, mi * r))
        };
        let (mut best, mut at) = (member(0.0, 0.0)?, (0.0, 0.0));
        let consider = |l1: f64, l2: f64, best: &mut (f64, Vector2<f64>, Matrix2<f64>), at: &mut (f64, f64)| {
            if let Some(m) = member(l1, l2).filter(|m| m.0 < best.0) {
                *best = m;
                *at = (l1, l2);
                true
            } else {
                false
            }
        };
        // A grid over the simplex, then a pattern search about its best point.
        for i in 0..=PENCIL_GRID {
            for j in 0..=(PENCIL_GRID - i) {
                consider(i as f64 / PENCIL_GRID as f64, j as f64 / PENCIL_GRID as f64, &mut best, &mut at);
            }
        }
        let mut step = 0.5 / PENCIL_GRID as f64;
        while step > PENCIL_MIN_STEP {
            let moved = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (1.0, -1.0), (-1.0, 1.0)]
                .iter()
                .any(|(dx, dy)| consider(at.0 + dx * step, at.1 + dy * step, &mut best, &mut at));
            if !moved {
                step *= 0.5;
            }
        }
        if at == (0.0, 0.0) {
            return Some(*self);
        }
        // The bound's rounding: a point on the exact boundary stays inside.
        let (_, centre, shape) = best;
        Some(Ellipse2 { centre: centre + z, shape: symmetrise(shape * (1.0 + PENCIL_MARGIN)) })
    }

    /// The range of coordinate `i` (0 or 1) over the points of the ellipse whose other
    /// coordinate lies in [lo, hi]; `None` when none does. At a fixed other coordinate t the
    /// ellipse's chord is cᵢ + (Sᵢⱼ/Sⱼⱼ)(t − cⱼ) ± √(Sᵢᵢ − Sᵢⱼ²/Sⱼⱼ)·√(1 − (t − cⱼ)²/Sⱼⱼ): its upper
    /// end is concave in t, the lower convex, so each is taken at its unconstrained extreme
    /// (the ellipse's own extreme point, t = cⱼ ± Sᵢⱼ/√Sᵢᵢ) clamped to the range.
    fn extent_within(&self, i: usize, lo: f64, hi: f64) -> Option<(f64, f64)> {
        let j = 1 - i;
        let (sii, sij, sjj) = (self.shape[(i, i)], self.shape[(i, j)], self.shape[(j, j)]);
        if !(sii > 0.0 && sjj > 0.0) {
            return None;
        }
        let (ci, cj, rj) = (self.centre[i], self.centre[j], sjj.sqrt());
        let (lo, hi) = (lo.max(cj - rj), hi.min(cj + rj));
        if hi < lo {
            return None;
        }
        let cond = (sii - sij * sij / sjj).max(0.0).sqrt();
        let end = |t: f64, sign: f64| {
            let u = (t - cj) / rj;
            ci + sij / sjj * (t - cj) + sign * cond * (1.0 - u * u).max(0.0).sqrt()
        };
        let peak = sij / sii.sqrt();
        Some((end((cj - peak).clamp(lo, hi), -1.0), end((cj + peak).clamp(lo, hi), 1.0)))
    }

    /// Point on the boundary at parameter θ: c + a·cos θ·u + b·sin θ·v.
    pub fn boundary_point(&self, theta: f64) -> Vector2<f64> {
        let (a, b, ang) = self.axes();
        let (u, v) = (Vector2::new(ang.cos(), ang.sin()), Vector2::new(-ang.sin(), ang.cos()));
        self.centre + u * (a * theta.cos()) + v * (b * theta.sin())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};
    use rand::{Rng, SeedableRng};

    fn rng() -> rand_chacha::ChaCha8Rng {
        rand_chacha::ChaCha8Rng::seed_from_u64(7)
    }

    /// A point drawn from the boundary or interior of E(c, P): c + L u, |u| ≤ 1.
    fn sample_in<const N: usize>(e: &Ellipsoid<N>, r: &mut impl Rng, on_boundary: bool) -> SVector<f64, N> {
        let L = Cholesky::new(e.shape).unwrap().l();
        let mut u = SVector::<f64, N>::from_fn(|_, _| r.gen_range(-1.0..1.0));
        let nrm = u.norm().max(1e-12);
        u /= nrm;
        let rad: f64 = if on_boundary { 1.0 } else { r.gen_range(0.0f64..1.0).powf(1.0 / N as f64) };
        e.centre + L * u * rad
    }

    #[test]
    fn eigenvalues_of_a_known_matrix() {
        // [[2,1],[1,2]] has eigenvalues 1 and 3.
        let ev = sym_eigenvalues(&Matrix2::new(2.0, 1.0, 1.0, 2.0));
        assert!((ev[0] - 1.0).abs() < 1e-12 && (ev[1] - 3.0).abs() < 1e-12);
        let d = Matrix4::from_diagonal(&Vector4::new(4.0, 1.0, 3.0, 2.0));
        let ev = sym_eigenvalues(&d);
        assert_eq!(ev, Vector4::new(1.0, 2.0, 3.0, 4.0));
    }

    #[test]
    fn one_dimensional_strip_gives_the_exact_interval() {
        // In 1-D, E ∩ strip is an interval and the min-volume ellipsoid is that interval itself.
        let e = Ellipsoid::<1>::new(SVector::from([0.0]), SMatrix::from([[4.0]])); // [-2, 2]
        let h = SVector::from([1.0]);
        match e.intersect_strip(&h, 1.5, 1.0, SumCriterion::Volume).unwrap() {
            StripOutcome::Cut(out) => {
                // exact intersection [0.5, 2]: centre 1.25, half-width 0.75
                assert!((out.centre[0] - 1.25).abs() < 1e-9, "{out:?}");
                assert!((out.shape[(0, 0)].sqrt() - 0.75).abs() < 1e-9, "{out:?}");
            }
            other => panic!("expected a cut, got {other:?}"),
        }
        assert_eq!(e.intersect_strip(&h, 5.0, 1.0, SumCriterion::Volume).unwrap(), StripOutcome::Miss);
        assert_eq!(e.intersect_strip(&h, 0.0, 3.0, SumCriterion::Volume).unwrap(), StripOutcome::Unchanged);
    }

    #[test]
    fn minkowski_of_two_balls_is_the_ball_of_summed_radii() {
        // B(r1) ⊕ B(r2) = B(r1 + r2) exactly, and both criteria find it: p = r1/r2.
        let P = Matrix2::identity() * 4.0; // radius 2
        let Q = Matrix2::identity() * 1.0; // radius 1
        for crit in [SumCriterion::Trace, SumCriterion::Volume] {
            let e = Ellipsoid::new(Vector2::zeros(), P).minkowski_sum(&Q, crit).unwrap();
            assert!((e.shape - Matrix2::identity() * 9.0).norm() < 1e-9, "{crit:?}: {e:?}");
        }
    }

    #[test]
    fn rank_one_volume_weight_matches_the_closed_form() {
        // DESIGN.md §3: for rank-one Q, p = [μ(n−1) + √(μ²(n−1)² + 4μn)]/(2μ), μ = tr(P⁻¹Q).
        let P = Matrix4::from_diagonal(&Vector4::new(4.0, 1.0, 9.0, 2.0));
        let g = Vector4::new(1.0, 0.5, -0.3, 2.0);
        let Q = g * g.transpose();
        let mu = (P.try_inverse().unwrap() * Q).trace();
        let n: f64 = 4.0;
        let expected = (mu * (n - 1.0) + (mu * mu * (n - 1.0) * (n - 1.0) + 4.0 * mu * n).sqrt()) / (2.0 * mu);
        let p = minkowski_weight(&P, &Q, SumCriterion::Volume).unwrap().unwrap();
        assert!((p / expected - 1.0).abs() < 1e-9, "{p} vs {expected}");
    }

    #[test]
    fn volume_weight_of_an_ill_conditioned_set_is_optimal() {
        // A sliver of a set (eigenvalues of P⁻¹Q from 3e-3 to 2e7, as after a deep cut) and the
        // process set: the weight satisfies the optimality condition p(p+1)Σν/(1+pν) = n, and
        // the sum is no larger in volume than with the trace weight.
        let P = Matrix4::from_diagonal(&Vector4::new(1.9e-8, 8.98e-2, 1.35e2, 1.23));
        let Q = Matrix4::from_diagonal(&Vector4::new(0.44, 6.2, 0.4, 28.0));
        let p = minkowski_weight(&P, &Q, SumCriterion::Volume).unwrap().unwrap();
        let nu: Vec<f64> = (0..4).map(|i| Q[(i, i)] / P[(i, i)]).collect();
        let f: f64 = p * (p + 1.0) * nu.iter().map(|v| v / (1.0 + p * v)).sum::<f64>();
        assert!((f - 4.0).abs() < 1e-6, "p = {p}: condition {f}");
        let e = Ellipsoid::new(Vector4::zeros(), P);
        let vol = e.minkowski_sum(&Q, SumCriterion::Volume).unwrap().log_volume().unwrap();
        let tr = e.minkowski_sum(&Q, SumCriterion::Trace).unwrap().log_volume().unwrap();
        assert!(vol <= tr + 1e-9, "{vol} vs {tr}");
    }

    #[test]
    fn sampled_minkowski_sums_lie_inside() {
        let mut r = rng();
        for trial in 0..50 {
            let Araw = Matrix4::from_fn(|_, _| r.gen_range(-1.0..1.0));
            let P = Araw * Araw.transpose() + Matrix4::identity() * 0.1;
            let g = Matrix4::from_fn(|_, j| if j < 2 { r.gen_range(-1.0..1.0) } else { 0.0 });
            let Q = g * g.transpose(); // rank 2: a degenerate noise set
            let e1 = Ellipsoid::new(Vector4::from_fn(|_, _| r.gen_range(-5.0..5.0)), P);
            let e2 = Ellipsoid::new(Vector4::zeros(), Q + Matrix4::identity() * 1e-12);
            for crit in [SumCriterion::Trace, SumCriterion::Volume, SumCriterion::Position] {
                let sum = e1.minkowski_sum(&Q, crit).unwrap();
                for _ in 0..200 {
                    let x = sample_in(&e1, &mut r, true) + sample_in(&e2, &mut r, true);
                    assert!(sum.contains(&x, 1e-9), "trial {trial} {crit:?}");
                }
            }
        }
    }

    #[test]
    fn sampled_strip_intersections_lie_inside() {
        let mut r = rng();
        let mut cuts = 0;
        let mut sampled_inside = 0;
        for trial in 0..300 {
            let Araw = Matrix4::from_fn(|_, _| r.gen_range(-1.0..1.0));
            let P = Araw * Araw.transpose() + Matrix4::identity() * 0.05;
            let e = Ellipsoid::new(Vector4::from_fn(|_, _| r.gen_range(-2.0..2.0)), P);
            let mut h = Vector4::from_fn(|_, _| r.gen_range(-1.0..1.0));
            if trial % 2 == 1 {
                // a normal in the position coordinates (as the tracker's measurements are)
                h[2] = 0.0;
                h[3] = 0.0;
            }
            let s = e.extent_along(&h);
            let y = h.dot(&e.centre) + r.gen_range(-1.5..1.5) * s;
            let sigma = r.gen_range(0.01..1.0) * s;
            for crit in [SumCriterion::Trace, SumCriterion::Volume, SumCriterion::Position] {
                match e.intersect_strip(&h, y, sigma, crit).unwrap() {
                    StripOutcome::Miss => {
                        assert!((y - h.dot(&e.centre)).abs() > sigma + s - 1e-12);
                    }
                    StripOutcome::Unchanged => {}
                    StripOutcome::Cut(out) => {
                        cuts += 1;
                        let mut inside = 0;
                        for _ in 0..4000 {
                            let x = sample_in(&e, &mut r, false);
                            if (y - h.dot(&x)).abs() <= sigma {
                                inside += 1;
                                assert!(out.contains(&x, 1e-9), "trial {trial} {crit:?}");
                            }
                        }
                        sampled_inside += inside;
                        // the optimum over the family is never worse than the prior set itself (q = 0)
                        match crit {
                            SumCriterion::Volume => {
                                assert!(out.log_volume().unwrap() <= e.log_volume().unwrap() + 1e-9)
                            }
                            SumCriterion::Trace => assert!(out.shape.trace() <= e.shape.trace() * (1.0 + 1e-9)),
                            // a normal outside the position coordinates: the volume criterion
                            SumCriterion::Position if trial % 2 == 0 => {
                                assert!(out.log_volume().unwrap() <= e.log_volume().unwrap() + 1e-9)
                            }
                            SumCriterion::Position => {
                                let area = |x: &Ellipsoid<4>| x.project2(0, 1).area();
                                assert!(area(&out) <= area(&e) * (1.0 + 1e-9), "trial {trial}")
                            }
                        }
                    }
                }
            }
        }
        assert!(cuts > 300, "too few cuts exercised: {cuts}");
        assert!(sampled_inside > 100_000, "too few samples of the exact set: {sampled_inside}");
    }

    #[test]
    fn volume_weights_beat_a_brute_force_scan() {
        let mut r = rng();
        for _ in 0..100 {
            let Araw = Matrix4::from_fn(|_, _| r.gen_range(-1.0..1.0));
            let P = Araw * Araw.transpose() + Matrix4::identity() * 0.05;
            let e = Ellipsoid::new(Vector4::zeros(), P);
            let h = Vector4::from_fn(|_, _| r.gen_range(-1.0..1.0));
            let s = e.extent_along(&h);
            // already-trimmed strip inside the extent, so the scan compares like with like
            let sigma = r.gen_range(0.05..0.9) * s;
            let y = r.gen_range(-1.0..1.0) * (s - sigma);
            let best = match e.intersect_strip(&h, y, sigma, SumCriterion::Volume).unwrap() {
                StripOutcome::Cut(o) => o.log_volume().unwrap(),
                _ => e.log_volume().unwrap(),
            };
            let scan = (0..4000)
                .map(|i| 10f64.powf(-4.0 + 8.0 * i as f64 / 4000.0))
                .filter_map(|q| e.intersect_strip_with_weight(&h, y, sigma, q).ok())
                .filter_map(|o| o.log_volume().ok())
                .fold(e.log_volume().unwrap(), f64::min);
            assert!(best <= scan + 1e-6, "closed form {best} worse than scan {scan}");
        }
    }

    #[test]
    fn trace_weights_beat_a_brute_force_scan() {
        let mut r = rng();
        for _ in 0..100 {
            let Araw = Matrix4::from_fn(|_, _| r.gen_range(-1.0..1.0));
            let P = Araw * Araw.transpose() + Matrix4::identity() * 0.05;
            let e = Ellipsoid::new(Vector4::zeros(), P);
            let h = Vector4::from_fn(|_, _| r.gen_range(-1.0..1.0));
            let s = e.extent_along(&h);
            let sigma = r.gen_range(0.05..0.9) * s;
            let y = r.gen_range(-1.0..1.0) * (s - sigma);
            let best = match e.intersect_strip(&h, y, sigma, SumCriterion::Trace).unwrap() {
                StripOutcome::Cut(o) => o.shape.trace(),
                _ => e.shape.trace(),
            };
            let scan = (0..4000)
                .map(|i| 10f64.powf(-4.0 + 8.0 * i as f64 / 4000.0))
                .filter_map(|q| e.intersect_strip_with_weight(&h, y, sigma, q).ok())
                .map(|o| o.shape.trace())
                .fold(e.shape.trace(), f64::min);
            assert!(best <= scan * (1.0 + 1e-6), "closed form {best} worse than scan {scan}");
        }
    }

    #[test]
    fn ellipse_axes_of_a_rotated_ellipse() {
        // semi-axes 5 and 2, major axis at 30°
        let ang = 30f64.to_radians();
        let R = Matrix2::new(ang.cos(), -ang.sin(), ang.sin(), ang.cos());
        let S = R * Matrix2::new(25.0, 0.0, 0.0, 4.0) * R.transpose();
        let e = Ellipse2 { centre: Vector2::new(1.0, 2.0), shape: S };
        let (a, b, th) = e.axes();
        assert!((a - 5.0).abs() < 1e-9 && (b - 2.0).abs() < 1e-9);
        assert!((th - ang).abs() < 1e-9);
        for k in 0..16 {
            let p = e.boundary_point(k as f64 * 0.4);
            assert!((e.mahalanobis2(&p) - 1.0).abs() < 1e-9);
        }
        assert!((e.area() - std::f64::consts::PI * 10.0).abs() < 1e-9);
    }

    /// By hand: a set far wider than the box leaves the box's own least-area ellipse, through
    /// its corners (semi-axes √2·a and √2·b, area 2π·a·b), centred on the box.
    #[test]
    fn a_wide_set_cut_by_a_box_leaves_the_box_s_own_ellipse() {
        let e = Ellipse2 { centre: Vector2::new(3.0, -2.0), shape: Matrix2::identity() * 1e8 };
        let (z, half) = (Vector2::new(10.0, 20.0), Vector2::new(4.0, 1.5));
        let out = e.within_box(&z, &half).unwrap();
        let want = 2.0 * std::f64::consts::PI * half.x * half.y;
        assert!((out.area() / want - 1.0).abs() < 1e-3, "area {} against {want}", out.area());
        assert!((out.centre - z).norm() < 1e-3, "centre {:?}", out.centre);
        let (a, b, _) = out.axes();
        assert!((a - 2f64.sqrt() * half.x).abs() < 1e-2 && (b - 2f64.sqrt() * half.y).abs() < 1e-2, "{a} {b}");
        // The box's corners lie on it (within the search's tolerance), so nothing of the box is cut.
        for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
            let corner = z + Vector2::new(sx * half.x, sy * half.y);
            assert!(out.mahalanobis2(&corner) <= 1.0 + 1e-9, "corner {corner:?}");
        }
        // A box holding the whole set leaves the set as it is.
        let small = Ellipse2 { centre: z, shape: Matrix2::new(4.0, 1.0, 1.0, 2.0) };
        let same = small.within_box(&z, &Vector2::new(100.0, 100.0)).unwrap();
        assert!((same.area() / small.area() - 1.0).abs() < 1e-6);
    }

    /// Sampled: every point of the ellipse inside the box lies in the joint cut, which is never
    /// larger than the ellipse, and never larger than the filter's cut by the two strips one
    /// after the other (that result is a member of the same pencil).
    #[test]
    fn the_joint_cut_holds_the_intersection_and_beats_two_cuts_in_turn() {
        let mut r = rng();
        let (mut sampled, mut tighter, mut empty_cuts) = (0, 0, 0);
        for trial in 0..300 {
            let Araw = Matrix2::from_fn(|_, _| r.gen_range(-3.0..3.0));
            let S = Araw * Araw.transpose() + Matrix2::identity() * 0.05;
            let e = Ellipsoid::new(Vector2::from_fn(|_, _| r.gen_range(-2.0..2.0)), S);
            let flat = e.project2(0, 1);
            let (ex, ey) = (S[(0, 0)].sqrt(), S[(1, 1)].sqrt());
            let z = e.centre + Vector2::new(r.gen_range(-1.0..1.0) * ex, r.gen_range(-1.0..1.0) * ey);
            let half = Vector2::new(r.gen_range(0.05..1.2) * ex, r.gen_range(0.05..1.2) * ey);
            let in_box = |p: &Vector2<f64>| (p.x - z.x).abs() <= half.x && (p.y - z.y).abs() <= half.y;
            let Some(out) = flat.within_box(&z, &half) else {
                // An empty intersection (a tilted set misses the box's corner region).
                empty_cuts += 1;
                for _ in 0..2000 {
                    assert!(!in_box(&sample_in(&e, &mut r, false)), "trial {trial}: a point of the intersection");
                }
                continue;
            };
            assert!(out.area() <= flat.area() * (1.0 + 1e-9), "trial {trial}");
            for _ in 0..2000 {
                let p = sample_in(&e, &mut r, false);
                if in_box(&p) {
                    sampled += 1;
                    assert!(out.mahalanobis2(&p) <= 1.0 + 1e-9, "trial {trial}: {p:?} outside");
                }
            }
            let mut turn = e;
            let mut empty = false;
            for (h, y, s) in [(Vector2::new(1.0, 0.0), z.x, half.x), (Vector2::new(0.0, 1.0), z.y, half.y)] {
                match turn.intersect_strip(&h, y, s, SumCriterion::Volume).unwrap() {
                    StripOutcome::Cut(next) => turn = next,
                    StripOutcome::Unchanged => {}
                    StripOutcome::Miss => empty = true,
                }
            }
            if !empty {
                let (joint, two) = (out.area(), turn.project2(0, 1).area());
                assert!(joint <= two * (1.0 + 1e-6), "trial {trial}: joint {joint} against two cuts {two}");
                tighter += (joint < two * 0.99) as usize;
            }
        }
        assert!(sampled > 50_000, "too few samples of the intersection: {sampled}");
        assert!(tighter > 30, "the joint cut was tighter on only {tighter} trials");
        assert!(empty_cuts < 30, "{empty_cuts} empty intersections");
    }
}
