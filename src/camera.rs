//! The pinhole camera of `gluLookAt` + `gluPerspective`.
//!
//! Primary rays and the view/projection matrices come from the same numbers,
//! so the ray caster and the rasterizer see the same pixels.

use glam::{DMat4, DVec3, DVec4};

/// A validated camera (see docs/scene-format.md, "Camera").
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: DVec3,
    /// Point looked at.
    pub look_at: DVec3,
    /// Up hint.
    pub up: DVec3,
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_y: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Near clipping depth (view space, along the forward axis), > 0.
    pub near: f64,
    /// Far clipping depth, > near.
    pub far: f64,
}

/// The camera's orthonormal frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    /// Unit forward, toward `look_at`.
    pub forward: DVec3,
    /// Unit right.
    pub right: DVec3,
    /// Unit true up.
    pub up: DVec3,
    /// `tan(fov_y / 2)`, the image plane's half height at distance 1.
    pub tan_half_fov: f64,
}

/// A primary ray: origin, unit direction and the parameter range that
/// covers view depths [near, far].
#[derive(Clone, Copy, Debug)]
pub(crate) struct PrimaryRay {
    /// The eye.
    pub origin: DVec3,
    /// Unit direction.
    pub dir: DVec3,
    /// `near / (dir . forward)`.
    pub t_min: f64,
    /// `far / (dir . forward)`.
    pub t_max: f64,
}

impl Camera {
    /// The frame: f = normalize(look_at - eye), r = normalize(f x up), u = r x f.
    pub(crate) fn frame(&self) -> Frame {
        let forward = (self.look_at - self.eye).normalize();
        let right = forward.cross(self.up).normalize();
        Frame {
            forward,
            right,
            up: right.cross(forward),
            tan_half_fov: (self.fov_y.to_radians() * 0.5).tan(),
        }
    }

    /// `width / height`.
    pub fn aspect(&self) -> f64 {
        self.width as f64 / self.height as f64
    }

    /// The ray through the image-plane point (`px`, `py`) in pixel units,
    /// x to the right from the left edge, y down from the top edge; the
    /// centre of pixel (i, j) is (i + 0.5, j + 0.5).
    pub(crate) fn ray(&self, frame: &Frame, px: f64, py: f64) -> PrimaryRay {
        let x = 2.0 * px / self.width as f64 - 1.0;
        let y = 1.0 - 2.0 * py / self.height as f64;
        let t = frame.tan_half_fov;
        let d = frame.forward + frame.right * (x * t * self.aspect()) + frame.up * (y * t);
        let dir = d.normalize();
        let cos = dir.dot(frame.forward);
        PrimaryRay {
            origin: self.eye,
            dir,
            t_min: self.near / cos,
            t_max: self.far / cos,
        }
    }

    /// The `gluLookAt` view matrix.
    pub fn view_matrix(&self) -> DMat4 {
        let Frame {
            forward, right, up, ..
        } = self.frame();
        DMat4::from_cols(
            DVec4::new(right.x, up.x, -forward.x, 0.0),
            DVec4::new(right.y, up.y, -forward.y, 0.0),
            DVec4::new(right.z, up.z, -forward.z, 0.0),
            DVec4::new(
                -right.dot(self.eye),
                -up.dot(self.eye),
                forward.dot(self.eye),
                1.0,
            ),
        )
    }

    /// The same perspective in WebGPU's (and Direct3D's, Metal's) clip
    /// space: depth z in [0, w], near at 0, far at w; y up, as in OpenGL.
    /// Vulkan's clip space has y down: negate the second row there.
    pub fn webgpu_projection_matrix(&self) -> DMat4 {
        let f = 1.0 / (self.fov_y.to_radians() * 0.5).tan();
        let (n, fa) = (self.near, self.far);
        DMat4::from_cols(
            DVec4::new(f / self.aspect(), 0.0, 0.0, 0.0),
            DVec4::new(0.0, f, 0.0, 0.0),
            DVec4::new(0.0, 0.0, fa / (n - fa), -1.0),
            DVec4::new(0.0, 0.0, fa * n / (n - fa), 0.0),
        )
    }

    /// The `gluPerspective` projection matrix (OpenGL clip space, z in [-w, w]).
    pub fn projection_matrix(&self) -> DMat4 {
        let f = 1.0 / (self.fov_y.to_radians() * 0.5).tan();
        let (n, fa) = (self.near, self.far);
        DMat4::from_cols(
            DVec4::new(f / self.aspect(), 0.0, 0.0, 0.0),
            DVec4::new(0.0, f, 0.0, 0.0),
            DVec4::new(0.0, 0.0, (fa + n) / (n - fa), -1.0),
            DVec4::new(0.0, 0.0, 2.0 * fa * n / (n - fa), 0.0),
        )
    }
}
