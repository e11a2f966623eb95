//! The optional fast `f32` projection a registry row may offer for building undistortion and rectification maps
//! ([`ModelInfo::fast_f32`](super::ModelInfo::fast_f32)): one output row of rays at a time, in straight-line code
//! the compiler can vectorise. It decides most pixels (the same pixel as [`Camera::project`](super::Camera::project),
//! computed in `f32`) and leaves NaN where the model itself must decide.

use nalgebra::Vector3;

/// A model's projection without Jacobians, in `f32`, for a row of rays `base + col * step`.
pub trait FastProjection: Send + Sync {
    /// Projects the rays `base + col * step` (`col = 0 ..`) into `mx`, `my`. Returns whether some pixel is left to
    /// the model (NaN in the output that is not a decision, see [`FastProjection::decided_none`]).
    fn project_row(&self, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool;
    /// Whether a NaN left for `ray` is the fast path's decision (the ray has no projection), not a question to the
    /// model.
    fn decided_none(&self, ray: &Vector3<f64>) -> bool;
}

/// The ray `base + col * step` of an output row, summed in `f64` (the sum cancels near the principal point, which
/// in `f32` would cost up to an ulp of `|base|`) and rounded to `f32` for the rest of the projection.
#[inline(always)]
pub(crate) fn ray_f32(base: &Vector3<f64>, step: &Vector3<f64>, col: usize) -> (f32, f32, f32) {
    // Through i32, which converts in vector registers (rows are far shorter than 2^31).
    let c = col as i32 as f64;
    ((base.x + step.x * c) as f32, (base.y + step.y * c) as f32, (base.z + step.z * c) as f32)
}
