//! The stages of a report, in the order [`super::run`] runs them: the
//! analytic references and the reference's own rows, the shading modes
//! level by level, and the convergence series. Each stage renders, times,
//! measures, writes its images, and tallies what the images' values
//! needed ([`Repairs`]).

use super::gpu::GpuRows;
use super::sweep::{self, Meter};
use super::{
    errors, lod, raycast, Config, Files, Level, LodInfo, ModeRow, ReferenceRows, Series,
    SeriesPoint, DEFAULT_NAME, DEFAULT_SCENE, MODE_HEATMAP_MAX,
};
use crate::error::Result;
use crate::film::{Film, Repairs};
use crate::geometry::Geometry;
use crate::pipeline::Prepared;
use crate::raster::{Mode, Rasterizer};
use crate::raycast::{Precision, RenderOptions};
use crate::scene::Scene;

/// What the stages share.
pub(super) struct Stages<'a> {
    pub scene: &'a Scene,
    pub config: &'a Config,
    /// Samples per area light of the references (`None`: the scene's own).
    pub area: Option<u32>,
    pub meter: Meter<'a>,
    pub files: Files,
    /// What every image's values needed, summed.
    pub repairs: Repairs,
    /// The GPU of the wgpu rows, if any.
    pub gpu: GpuRows,
}

impl Stages<'_> {
    /// Keeps an image's repairs in the tally and gives the image.
    fn keep(&mut self, (film, repairs): (Film, Repairs)) -> Film {
        self.repairs.merge(&repairs);
        film
    }

    /// A copy of the scene file (`scene.toml` or `scene.json`) in the
    /// report folder, as a record; its name, if the text could be read.
    pub fn copy_scene(&mut self, name: &str) -> Result<Option<String>> {
        let scene = self.scene;
        let text = std::fs::read_to_string(&scene.file)
            .ok()
            .or_else(|| (name == DEFAULT_NAME).then(|| DEFAULT_SCENE.to_string()));
        let Some(text) = text else {
            return Ok(None);
        };
        let json = scene
            .file
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let rel = if json { "scene.json" } else { "scene.toml" };
        self.files.text(rel, &text)?;
        Ok(Some(rel.to_string()))
    }

    /// The analytic references (without shadows: reference a; with
    /// shadows; in f32) and the reference's own rows. Gives reference a.
    pub fn references(&mut self) -> Result<(Film, ReferenceRows)> {
        let scene = self.scene;
        let analytic = Prepared::from_scene(scene.clone(), false, 0.0);
        let base = RenderOptions {
            samples_per_pixel: Some(1),
            light_samples: self.area,
            ..RenderOptions::default()
        };
        let no_shadows = RenderOptions {
            no_shadows: true,
            ..base.clone()
        };
        let f32_options = RenderOptions {
            precision: Precision::F32,
            ..base.clone()
        };
        let cost = sweep::raycast_cost(scene, 1, self.area);
        let (reference, t_ref) = self.meter.time(cost, |p| {
            raycast(&analytic, &no_shadows, p, &self.config.cancel)
        });
        let reference = self.keep(reference);
        let (shadowed, t_shadowed) = self
            .meter
            .time(cost, |p| raycast(&analytic, &base, p, &self.config.cancel));
        let shadowed = self.keep(shadowed);
        let (single, t_single) = self.meter.time(cost, |p| {
            raycast(&analytic, &f32_options, p, &self.config.cancel)
        });
        let single = self.keep(single);
        let files = &mut self.files;
        files.png("images/analytic.png", &reference)?;
        files.exr(
            "images/analytic.exr",
            &reference,
            &no_shadows.describe(scene),
        )?;
        files.png("images/analytic_shadows.png", &shadowed)?;
        files.exr(
            "images/analytic_shadows.exr",
            &shadowed,
            &base.describe(scene),
        )?;
        files.png("images/analytic_f32.png", &single)?;
        files.heatmap("heatmaps/shadows_left_out.png", &shadowed, &reference, None)?;
        files.heatmap("heatmaps/f32_vs_f64.png", &shadowed, &single, None)?;
        let rows = ReferenceRows {
            light_samples: self.area,
            no_shadows: t_ref,
            shadows: t_shadowed,
            shadows_left_out: errors(&shadowed, &reference)?,
            f32_time: t_single,
            f32_vs_f64: errors(&shadowed, &single)?,
        };
        Ok((reference, rows))
    }

    /// Every level of [`sweep::level_plan`]: the levels, per level a row
    /// for each mode and for the ray cast of the level's mesh, and how the
    /// mesh levels were made when the scene has OBJ meshes.
    pub fn levels(
        &mut self,
        reference: &Film,
    ) -> Result<(Vec<Level>, Vec<ModeRow>, Option<LodInfo>)> {
        let ratios = sweep::mesh_ratios(self.scene, self.config);
        let meshes = (!ratios.is_empty())
            .then(|| {
                let (floor, cancel) = (self.config.lod_floor, &self.config.cancel);
                sweep::MeshLevels::build(self.scene, &ratios, floor, cancel)
            })
            .transpose()?;
        let mut levels = Vec::new();
        let mut modes = Vec::new();
        for (li, planned) in sweep::level_plan(self.scene, self.config)
            .into_iter()
            .enumerate()
        {
            let (level, rows) = self.level(li, planned, meshes.as_ref(), reference)?;
            levels.push(level);
            modes.extend(rows);
        }
        let lod = meshes.map(|m| LodInfo {
            simplifier: lod::SIMPLIFIER.to_string(),
            ratios: m.ratios.clone(),
            floor: self.config.lod_floor,
            meshes: m.triangle_counts(),
            simplify_s: m.seconds,
        });
        Ok((levels, modes, lod))
    }

    /// One level: the scene tessellated (and its meshes at their level of
    /// detail), its mesh ray cast (reference b), and each mode drawn and
    /// measured against both references.
    fn level(
        &mut self,
        li: usize,
        planned: sweep::PlannedLevel,
        meshes: Option<&sweep::MeshLevels>,
        reference: &Film,
    ) -> Result<(Level, Vec<ModeRow>)> {
        self.config.cancel.check()?;
        let scene = self.scene;
        let stacks = planned.stacks;
        let grid = self.config.plane_grid(stacks);
        let mut level_scene = sweep::tessellated(scene, stacks, grid);
        let (mesh_triangles, lod_stalled) = match (meshes, planned.lod) {
            (Some(m), Some(k)) => m.apply(&mut level_scene, k),
            _ => (0, false),
        };
        let geometry = Geometry::build(&level_scene, true);
        let spheres = scene
            .objects
            .iter()
            .filter(|o| matches!(o.shape, crate::scene::Shape::Sphere { .. }))
            .count() as u64;
        let level = Level {
            stacks,
            plane_grid: grid,
            sphere_triangles: spheres * sweep::uv_triangles(stacks),
            lod_ratio: meshes.zip(planned.lod).map(|(m, k)| m.ratios[k]),
            mesh_triangles,
            lod_stalled,
            triangles: geometry.triangles.len() as u64,
        };
        let mesh = Prepared::from_scene(level_scene.clone(), true, 0.0);
        let no_shadows = RenderOptions {
            samples_per_pixel: Some(1),
            light_samples: self.area,
            no_shadows: true,
            ..RenderOptions::default()
        };
        let cost = sweep::raycast_cost(&level_scene, 1, self.area);
        let (mesh_film, t_mesh) = self.meter.time(cost, |p| {
            raycast(&mesh, &no_shadows, p, &self.config.cancel)
        });
        let mesh_film = self.keep(mesh_film);
        drop(mesh);
        let rasterizer = Rasterizer::new(&level_scene, &geometry);
        let mut rows = Vec::new();
        for mode in Mode::ALL {
            let cost = sweep::raster_cost(&level_scene);
            let (film, time) = self.meter.time(cost, |p| {
                let (film, stats) = rasterizer.draw(mode);
                p(cost);
                (film, stats.repairs)
            });
            let film = self.keep(film);
            let images = Images {
                film: &film,
                reference,
                mesh: Some(&mesh_film),
            };
            rows.push(self.row(mode.name(), li, &level, time, images)?);
        }
        let cost = sweep::raster_cost(&level_scene);
        let meter = &self.meter;
        let gpu_rows = self.gpu.draw(
            &level_scene,
            &geometry,
            |warm| meter.runs(warm),
            &self.config.cancel,
        )?;
        (self.meter.progress)(3 * self.meter.planned(cost));
        for (renderer, film, repairs, time) in gpu_rows {
            let film = self.keep((film, repairs));
            let images = Images {
                film: &film,
                reference,
                mesh: Some(&mesh_film),
            };
            rows.push(self.row(&renderer, li, &level, time, images)?);
        }
        let images = Images {
            film: &mesh_film,
            reference,
            mesh: None,
        };
        rows.push(self.row("raycast_mesh", li, &level, t_mesh, images)?);
        Ok((level, rows))
    }

    /// The row of `renderer` at level `li`: its errors, image and heatmaps.
    fn row(
        &mut self,
        renderer: &str,
        li: usize,
        level: &Level,
        time: sweep::Timing,
        images: Images,
    ) -> Result<ModeRow> {
        let tag = match level.lod_ratio {
            None => format!("uv{:03}_{renderer}", level.stacks),
            Some(r) => format!("uv{:03}_lod{:06.0}_{renderer}", level.stacks, r * 1e5),
        };
        let vs_mesh = match images.mesh {
            Some(mesh) => Some(errors(mesh, images.film)?),
            None => None,
        };
        let vs_analytic = errors(images.reference, images.film)?;
        let files = &mut self.files;
        let max = Some(MODE_HEATMAP_MAX);
        let image = files.png(&format!("images/{tag}.png"), images.film)?;
        let heatmap_analytic = files.heatmap(
            &format!("heatmaps/{tag}_vs_analytic.png"),
            images.reference,
            images.film,
            max,
        )?;
        let heatmap_mesh = match images.mesh {
            Some(mesh) => {
                let rel = format!("heatmaps/{tag}_vs_mesh.png");
                Some(files.heatmap(&rel, mesh, images.film, max)?)
            }
            None => None,
        };
        Ok(ModeRow {
            renderer: renderer.to_string(),
            level: li,
            stacks: level.stacks,
            lod_ratio: level.lod_ratio,
            sphere_triangles: level.sphere_triangles,
            triangles: level.triangles,
            time,
            vs_analytic,
            vs_mesh,
            image,
            heatmap_analytic,
            heatmap_mesh,
        })
    }

    /// The convergence series: samples per pixel, and area-light samples
    /// (on the scene with a square light if it has none), at a few
    /// thousand pixels.
    pub fn convergence(&mut self) -> Result<(Series, Series)> {
        let area = self.area;
        let small = sweep::resized(self.scene, self.config.convergence_pixels);
        let spp = self.series(SeriesSpec {
            name: "spp",
            description: "samples per pixel (stratified k x k, box filter), shadows on".into(),
            scene: &small,
            reference: self.config.spp_reference,
            samples: &self.config.spp_series,
            options: &|n| RenderOptions {
                samples_per_pixel: Some(n),
                light_samples: area,
                ..RenderOptions::default()
            },
        })?;
        let (lit, what) = sweep::with_area_light(&small);
        let light_samples = self.series(SeriesSpec {
            name: "light_samples",
            description: format!("samples per area light, 1 sample per pixel, shadows on ({what})"),
            scene: &lit,
            reference: self.config.light_reference,
            samples: &self.config.light_series,
            options: &|n| RenderOptions {
                samples_per_pixel: Some(1),
                light_samples: Some(n),
                ..RenderOptions::default()
            },
        })?;
        Ok((spp, light_samples))
    }

    /// One series: its reference, then each sample count, timed and
    /// measured against it, with the fitted slope.
    fn series(&mut self, spec: SeriesSpec) -> Result<Series> {
        self.config.cancel.check()?;
        let prepared = Prepared::from_scene(spec.scene.clone(), false, 0.0);
        let light_samples = |o: &RenderOptions| o.light_samples;
        let cost = |n: u32| {
            let o = (spec.options)(n);
            sweep::raycast_cost(
                spec.scene,
                o.samples_per_pixel.unwrap_or(1),
                light_samples(&o),
            )
        };
        let ref_options = (spec.options)(spec.reference);
        let (reference, reference_time) = self
            .meter
            .once(|p| raycast(&prepared, &ref_options, p, &self.config.cancel));
        let reference = self.keep(reference);
        let name = spec.name;
        self.files
            .png(&format!("convergence/{name}_reference.png"), &reference)?;
        let mut points = Vec::new();
        for &n in spec.samples {
            let options = (spec.options)(n);
            let (film, time) = self.meter.time(cost(n), |p| {
                raycast(&prepared, &options, p, &self.config.cancel)
            });
            let film = self.keep(film);
            points.push(SeriesPoint {
                samples: n,
                time,
                errors: errors(&reference, &film)?,
                image: self
                    .files
                    .png(&format!("convergence/{name}_{n:04}.png"), &film)?,
            });
        }
        let slope = sweep::log_log_slope(
            &points
                .iter()
                .map(|p| (f64::from(p.samples), p.errors.rmse))
                .collect::<Vec<_>>(),
        );
        Ok(Series {
            name: name.to_string(),
            description: spec.description,
            width: spec.scene.camera.width,
            height: spec.scene.camera.height,
            reference_samples: spec.reference,
            reference_time,
            points,
            slope,
        })
    }
}

/// An image and the references it is measured against.
struct Images<'a> {
    film: &'a Film,
    /// The analytic reference (a).
    reference: &'a Film,
    /// The ray cast of the same mesh (b), for the rasterizer's modes.
    mesh: Option<&'a Film>,
}

/// What a convergence series renders.
struct SeriesSpec<'a> {
    name: &'a str,
    description: String,
    scene: &'a Scene,
    reference: u32,
    samples: &'a [u32],
    options: &'a dyn Fn(u32) -> RenderOptions,
}
