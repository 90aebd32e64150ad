//! Embree 3 as the benchmark's anchor: a minimal FFI to the system
//! `libembree3` (Debian: `libembree-dev`), one triangle geometry built with
//! `RTC_BUILD_QUALITY_HIGH`, traced one ray at a time with `rtcIntersect1`
//! and `rtcOccluded1`, as docs/bvh-bench.md prescribes.

use std::ffi::{c_char, c_uint, c_void, CString};

use super::{Backend, Mesh};
use crate::accel::Ray32;
use crate::error::{Error, Result};

type Device = *mut c_void;
type Scene = *mut c_void;
type Geometry = *mut c_void;

const GEOMETRY_TYPE_TRIANGLE: c_uint = 0;
const BUFFER_TYPE_INDEX: c_uint = 0;
const BUFFER_TYPE_VERTEX: c_uint = 1;
const FORMAT_UINT3: c_uint = 0x5003;
const FORMAT_FLOAT3: c_uint = 0x9003;
const BUILD_QUALITY_HIGH: c_uint = 2;
const INVALID_GEOMETRY_ID: c_uint = u32::MAX;

/// `RTCIntersectContext` with `RTC_MAX_INSTANCE_LEVEL_COUNT` = 1 (Debian's).
#[repr(C)]
struct Context {
    flags: c_uint,
    filter: *const c_void,
    inst_id: [c_uint; 1],
}

impl Context {
    /// What `rtcInitIntersectContext` (a header inline) sets.
    fn new() -> Context {
        Context {
            flags: 0,
            filter: std::ptr::null(),
            inst_id: [INVALID_GEOMETRY_ID],
        }
    }
}

#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct RtcRay {
    org: [f32; 3],
    tnear: f32,
    dir: [f32; 3],
    time: f32,
    tfar: f32,
    mask: c_uint,
    id: c_uint,
    flags: c_uint,
}

#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct RtcHit {
    ng: [f32; 3],
    u: f32,
    v: f32,
    prim_id: c_uint,
    geom_id: c_uint,
    inst_id: [c_uint; 1],
}

#[repr(C)]
struct RayHit {
    ray: RtcRay,
    hit: RtcHit,
}

#[link(name = "embree3")]
extern "C" {
    fn rtcNewDevice(config: *const c_char) -> Device;
    fn rtcReleaseDevice(device: Device);
    fn rtcGetDeviceError(device: Device) -> c_uint;
    fn rtcNewScene(device: Device) -> Scene;
    fn rtcSetSceneBuildQuality(scene: Scene, quality: c_uint);
    fn rtcCommitScene(scene: Scene);
    fn rtcReleaseScene(scene: Scene);
    fn rtcNewGeometry(device: Device, kind: c_uint) -> Geometry;
    fn rtcSetNewGeometryBuffer(
        geometry: Geometry,
        kind: c_uint,
        slot: c_uint,
        format: c_uint,
        byte_stride: usize,
        count: usize,
    ) -> *mut c_void;
    fn rtcSetGeometryBuildQuality(geometry: Geometry, quality: c_uint);
    fn rtcCommitGeometry(geometry: Geometry);
    fn rtcAttachGeometry(scene: Scene, geometry: Geometry) -> c_uint;
    fn rtcReleaseGeometry(geometry: Geometry);
    fn rtcIntersect1(scene: Scene, context: *mut Context, rayhit: *mut RayHit);
    fn rtcOccluded1(scene: Scene, context: *mut Context, ray: *mut RtcRay);
}

/// An Embree device and committed scene.
pub struct Embree {
    device: Device,
    scene: Scene,
}

// SAFETY: a committed Embree scene may be traced from any number of threads
// at once (Embree's documented contract); nothing mutates it after commit.
unsafe impl Send for Embree {}
unsafe impl Sync for Embree {}

impl Embree {
    /// Builds the scene on `threads` Embree threads.
    pub fn build(mesh: &Mesh, threads: usize) -> Result<Embree> {
        let config = CString::new(format!("threads={threads}")).expect("no NUL");
        // SAFETY: plain Embree API calls in their documented order; the
        // buffers Embree allocates are filled within their stated sizes.
        unsafe {
            let device = rtcNewDevice(config.as_ptr());
            if device.is_null() {
                return Err(Error::Usage("Embree: cannot create a device".into()));
            }
            let scene = rtcNewScene(device);
            rtcSetSceneBuildQuality(scene, BUILD_QUALITY_HIGH);
            let geometry = rtcNewGeometry(device, GEOMETRY_TYPE_TRIANGLE);
            rtcSetGeometryBuildQuality(geometry, BUILD_QUALITY_HIGH);
            let n = mesh.positions.len();
            // One float of slack: Embree may read 16 bytes at the last vertex.
            let v =
                rtcSetNewGeometryBuffer(geometry, BUFFER_TYPE_VERTEX, 0, FORMAT_FLOAT3, 12, n + 1)
                    as *mut [f32; 3];
            let i = rtcSetNewGeometryBuffer(
                geometry,
                BUFFER_TYPE_INDEX,
                0,
                FORMAT_UINT3,
                12,
                mesh.indices.len(),
            ) as *mut [u32; 3];
            if v.is_null() || i.is_null() {
                rtcReleaseGeometry(geometry);
                rtcReleaseScene(scene);
                rtcReleaseDevice(device);
                return Err(Error::Usage("Embree: cannot allocate the mesh".into()));
            }
            std::ptr::copy_nonoverlapping(mesh.positions.as_ptr(), v, n);
            v.add(n).write([0.0; 3]);
            std::ptr::copy_nonoverlapping(mesh.indices.as_ptr(), i, mesh.indices.len());
            rtcCommitGeometry(geometry);
            rtcAttachGeometry(scene, geometry);
            rtcReleaseGeometry(geometry);
            rtcCommitScene(scene);
            let err = rtcGetDeviceError(device);
            let e = Embree { device, scene };
            if err != 0 {
                return Err(Error::Usage(format!(
                    "Embree: error {err} building the scene"
                )));
            }
            Ok(e)
        }
    }
}

impl Drop for Embree {
    fn drop(&mut self) {
        // SAFETY: both handles are ours and released once.
        unsafe {
            rtcReleaseScene(self.scene);
            rtcReleaseDevice(self.device);
        }
    }
}

fn rtc_ray(r: &Ray32) -> RtcRay {
    RtcRay {
        org: r.origin,
        tnear: r.tmin,
        dir: r.dir,
        time: 0.0,
        tfar: r.tmax,
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

impl Backend for Embree {
    fn closest(&self, rays: &[Ray32], t: &mut [f32]) {
        let mut ctx = Context::new();
        for (r, t) in rays.iter().zip(t) {
            let mut rh = RayHit {
                ray: rtc_ray(r),
                hit: RtcHit {
                    ng: [0.0; 3],
                    u: 0.0,
                    v: 0.0,
                    prim_id: INVALID_GEOMETRY_ID,
                    geom_id: INVALID_GEOMETRY_ID,
                    inst_id: [INVALID_GEOMETRY_ID],
                },
            };
            // SAFETY: a committed scene, a valid context and ray/hit.
            unsafe { rtcIntersect1(self.scene, &mut ctx, &mut rh) };
            *t = if rh.hit.geom_id == INVALID_GEOMETRY_ID {
                f32::INFINITY
            } else {
                rh.ray.tfar
            };
        }
    }

    fn occluded(&self, rays: &[Ray32], hit: &mut [bool]) {
        let mut ctx = Context::new();
        for (r, h) in rays.iter().zip(hit) {
            let mut ray = rtc_ray(r);
            // SAFETY: as above; Embree sets tfar to -inf on a hit.
            unsafe { rtcOccluded1(self.scene, &mut ctx, &mut ray) };
            *h = ray.tfar == f32::NEG_INFINITY;
        }
    }
}
