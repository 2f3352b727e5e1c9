//! The conventions of the reference renderer, written down once. The GPU verifier uses the
//! same constants (and `Camera::view_projection`), so both paths rasterise the same image.
//!
//! - **World**: right-handed, units arbitrary. A camera looks from `position` at `target`;
//!   `up` fixes the roll. View space is OpenGL-like: x right, y up, the camera looks down −z.
//! - **Projection**: perspective, vertical field of view in degrees, aspect = width / height.
//!   Clip space is the WebGPU / Vulkan / D3D one: x, y ∈ [−w, w] with y up, **depth z ∈ [0, w]**
//!   (near plane → 0, far plane → 1 after the divide), not OpenGL's [−1, 1].
//! - **Image**: row 0 is the **top** of the image (NDC y = +1); pixel (x, y) covers
//!   [x, x+1] × [y, y+1] in pixel units and its centre is at +0.5. Screen position of NDC
//!   (x, y): ((x + 1)/2 · W, (1 − y)/2 · H).
//! - **Rasterisation**: vertices snap to a 1/2^[`SUBPIXEL_BITS`] pixel grid (Vulkan and D3D
//!   hardware use 8 bits); sample positions lie on the same grid; coverage is an exact integer
//!   edge test with the **top-left fill rule**, so shared edges are watertight and no sample is
//!   counted twice. No back-face culling. Depth test: less, ties keep the earlier triangle
//!   (draw order = face order, then the two triangles of a quad in order).
//! - **Geometry**: each Ptex face is a quad with corners v0..v3 at uv (0,0), (1,0), (1,1),
//!   (0,1) (DESIGN.md §3.1); it is drawn as the two triangles [`QUAD_TRIANGLES`], both carrying
//!   the face id. Face uv is interpolated perspective-correctly per triangle (what a GPU does
//!   with per-vertex uv), so a non-planar or non-parallelogram quad has a crease on v0–v2.
//! - **Pixel value**: the box filter of n×n stratified samples over the pixel; samples that
//!   hit nothing contribute [`BACKGROUND`] (transparent black), so RGB is premultiplied by the
//!   coverage A. Colour is linear.

/// Sub-pixel precision of vertex snapping and sample positions, in bits.
pub const SUBPIXEL_BITS: u32 = 8;
/// Sub-pixel grid steps per pixel.
pub const SUBPIXEL_STEPS: i64 = 1 << SUBPIXEL_BITS;
/// Offset of a pixel centre from its top-left corner, in pixels.
pub const PIXEL_CENTRE: f64 = 0.5;
/// Depth after the perspective divide at the near and far planes.
pub const DEPTH_RANGE: (f64, f64) = (0.0, 1.0);
/// Corner uv of a Ptex quad, v0..v3.
pub const CORNER_UV: [[f64; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
/// The two triangles of a quad, as corner indices; both carry the face id.
pub const QUAD_TRIANGLES: [[usize; 3]; 2] = [[0, 1, 2], [0, 2, 3]];
/// RGBA of a sample that hits no face.
pub const BACKGROUND: [f32; 4] = [0.0, 0.0, 0.0, 0.0];
/// Default n of the n×n samples per pixel (DESIGN.md §7.2).
pub const DEFAULT_SAMPLES_PER_AXIS: u32 = 16;
/// Face id stored for a pixel that no face covers.
pub const NO_FACE: u32 = u32::MAX;
/// Triangles are clipped in clip space against |x|, |y| ≤ GUARD_BAND · w (and the near plane),
/// so that snapped coordinates stay small; this changes nothing inside the image.
pub const GUARD_BAND: f64 = 4.0;
/// Largest image side accepted.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Largest n of n×n samples per pixel accepted.
pub const MAX_SAMPLES_PER_AXIS: u32 = 64;
