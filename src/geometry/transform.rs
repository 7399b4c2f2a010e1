//! 2-D affine maps between named coordinate spaces, `p_b = M p_a + t`, named `b_from_a`.
//!
//! For a panning camera `scene_from_image` is the composition of the per-frame camera motions;
//! an ellipse maps through an affine map exactly: E(c, S) ↦ E(Mc + t, M S Mᵀ).

use nalgebra::{Matrix2, Vector2};

/// An affine map of the plane, `p ↦ M p + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine2 {
    pub m: Matrix2<f64>,
    pub t: Vector2<f64>,
}

impl Default for Affine2 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Affine2 {
    pub fn identity() -> Self {
        Self { m: Matrix2::identity(), t: Vector2::zeros() }
    }

    pub fn translation(dx: f64, dy: f64) -> Self {
        Self { m: Matrix2::identity(), t: Vector2::new(dx, dy) }
    }

    pub fn apply(&self, p: &Vector2<f64>) -> Vector2<f64> {
        self.m * p + self.t
    }

    /// `self ∘ other`: first `other`, then `self` (so `c_from_a = c_from_b.compose(&b_from_a)`).
    pub fn compose(&self, other: &Affine2) -> Affine2 {
        Affine2 { m: self.m * other.m, t: self.m * other.t + self.t }
    }

    /// The inverse map, or `None` when the linear part is singular.
    pub fn inverse(&self) -> Option<Affine2> {
        let mi = self.m.try_inverse()?;
        Some(Affine2 { m: mi, t: -(mi * self.t) })
    }
}

/// One frame's camera motion, as maps between the named coordinate spaces.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CameraMotion {
    /// Maps pixels of the previous frame to this frame: p_k = p_{k−1} + d.
    pub image_from_prev: Affine2,
    /// Maps this frame's pixels to the scene (the first frame's pixels).
    pub scene_from_image: Affine2,
    /// The camera's roll from the previous frame to this one near the target, radians: the image
    /// turned by this angle (from +x towards +y, image axes) about any point. `image_from_prev`
    /// is the motion where the target is, so it holds the roll's effect on the target's position;
    /// this is what the roll does to its appearance (0 when not clearly measured).
    pub roll_rad: f64,
    /// Which stage measured `image_from_prev`: only the fine stage's is held to the stated
    /// camera-motion bound (`filter.ego_bound_px`).
    pub stage: MotionStage,
    /// The fine stage's own bound on the error of `image_from_prev` at the target, px per axis,
    /// from its patches' agreement (`egomotion.bound_sigmas`; 0 when not measured or not asked
    /// for). The filter's process bound takes the larger of it and `filter.ego_bound_px`.
    pub bound_px: f64,
}

impl CameraMotion {
    /// No motion, the scene being this frame.
    pub fn identity() -> Self {
        Self {
            image_from_prev: Affine2::identity(),
            scene_from_image: Affine2::identity(),
            roll_rad: 0.0,
            stage: MotionStage::Fine,
            bound_px: 0.0,
        }
    }
}

/// How a frame's camera motion was measured (`cam_stage` in `--csv-extra`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MotionStage {
    /// The median shift of at least three background patches the fine stage found again at
    /// full resolution, or nothing to measure (the first frame, a camera stated still): held to
    /// `filter.ego_bound_px`.
    #[default]
    Fine,
    /// The fine stage found too few patches; the coarse stage's phase correlation alone, on the
    /// shrunk frame. Where both stages ran on the aerial clips, it differed from the fine one by
    /// 0.5–2.8 px (median per run) and up to 8.5 px; on the frames it was used alone, a wider
    /// fine search placed it 12–16 px off (median, clean clips) and up to 28 px: far beyond the
    /// stated bound (docs/aerial-record.md, "A frame whose camera motion was not measured").
    Coarse,
    /// Neither stage measured it (the phase correlation's peak too weak): the previous frame's
    /// motion, held.
    Held,
}

impl MotionStage {
    /// True when the motion is held to the stated bound.
    pub fn measured(self) -> bool {
        self == MotionStage::Fine
    }

    /// Its word in `--csv-extra`'s `cam_stage`.
    pub fn as_str(self) -> &'static str {
        match self {
            MotionStage::Fine => "fine",
            MotionStage::Coarse => "coarse",
            MotionStage::Held => "held",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_and_inverse_round_trip() {
        let a = Affine2 { m: Matrix2::new(0.9, -0.1, 0.1, 0.9), t: Vector2::new(3.0, -2.0) };
        let b = Affine2::translation(-5.0, 7.0);
        let p = Vector2::new(1.5, 2.5);
        assert!((a.compose(&b).apply(&p) - a.apply(&b.apply(&p))).norm() < 1e-12);
        let ai = a.inverse().unwrap();
        assert!((ai.apply(&a.apply(&p)) - p).norm() < 1e-12);
    }
}
