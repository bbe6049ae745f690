//! A CPU painter for egui's tessellated output, used where no GPU adapter opens.
//!
//! It does what egui-wgpu does with [`super::headless::TARGET_FORMAT`] (a gamma-space
//! `Rgba8Unorm` target and `RendererOptions::PREDICTABLE`): every colour stays in gamma
//! space, premultiplied; a fragment's colour is the vertex colour times the texel (bilinear
//! at texel centres, or nearest, with the texture's wrap mode); it is blended with
//! `src + dst·(1 − src_a)` (alpha: `src_a·(1 − dst_a) + dst_a`) and stored rounded to u8;
//! clip rectangles are rounded to whole pixels as egui-wgpu's scissor rectangles are.
//! Triangles are rasterised at pixel centres with vertices snapped to 1/256 pixel and the
//! top-left fill rule, so the feathered edges egui tessellates are blended exactly once.
//! Bands of rows are painted in parallel; within a band, primitives keep their order.

use std::collections::HashMap;

use egui::epaint::{ClippedPrimitive, Primitive, Vertex};
use egui::{Color32, ImageData, TextureFilter, TextureId, TextureOptions, TextureWrapMode};
use image::RgbaImage;
use rayon::prelude::*;

/// Sub-pixel steps per pixel of the snapped vertex positions (8 bits, as Vulkan's).
const SUBPIXEL: i64 = 256;
/// Rows per band of parallel work.
const BAND_ROWS: usize = 16;

/// One texture as egui sent it: premultiplied gamma-space RGBA texels and its options.
struct Texture {
    size: [usize; 2],
    texels: Vec<Color32>,
    options: TextureOptions,
}

impl Texture {
    fn texel(&self, x: i64, y: i64) -> [f32; 4] {
        let [w, h] = [self.size[0] as i64, self.size[1] as i64];
        let (x, y) = (
            wrap(x, w, self.options.wrap_mode),
            wrap(y, h, self.options.wrap_mode),
        );
        let c = self.texels[(y * w + x) as usize];
        [c.r(), c.g(), c.b(), c.a()].map(|v| f32::from(v) / 255.0)
    }

    /// The texel colour at normalised coordinates `uv`, filtered as egui-wgpu's
    /// predictable filtering does (magnification filter; glyphs and maps are never
    /// minified far enough here for the difference to show).
    fn sample(&self, u: f32, v: f32) -> [f32; 4] {
        let [w, h] = [self.size[0] as f32, self.size[1] as f32];
        if self.options.magnification == TextureFilter::Nearest {
            return self.texel((u * w).floor() as i64, (v * h).floor() as i64);
        }
        let (x, y) = (u * w - 0.5, v * h - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let [tl, tr, bl, br] = [
            self.texel(x0, y0),
            self.texel(x0 + 1, y0),
            self.texel(x0, y0 + 1),
            self.texel(x0 + 1, y0 + 1),
        ];
        std::array::from_fn(|k| {
            let top = tl[k] + (tr[k] - tl[k]) * fx;
            let bottom = bl[k] + (br[k] - bl[k]) * fx;
            top + (bottom - top) * fy
        })
    }
}

fn wrap(i: i64, n: i64, mode: TextureWrapMode) -> i64 {
    match mode {
        TextureWrapMode::Repeat => i.rem_euclid(n),
        TextureWrapMode::MirroredRepeat => {
            let phase = i.rem_euclid(2 * n);
            phase.min(2 * n - 1 - phase)
        }
        TextureWrapMode::ClampToEdge => i.clamp(0, n - 1),
    }
}

/// The textures egui has sent, and the painting of frames with them.
#[derive(Default)]
pub struct CpuRenderer {
    textures: HashMap<TextureId, Texture>,
}

/// A triangle ready to rasterise: snapped positions, its vertices, its texture and the
/// pixel rectangle it may touch.
struct Triangle<'a> {
    fixed: [[i64; 2]; 3],
    vertices: [&'a Vertex; 3],
    texture: Option<&'a Texture>,
    /// Inclusive-exclusive pixel bounds: x0, y0, x1, y1.
    bounds: [i64; 4],
}

impl CpuRenderer {
    /// A renderer with no textures yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Applies one frame's texture uploads (full images and partial updates).
    pub fn set_textures(&mut self, delta: &egui::TexturesDelta) {
        for (id, image_delta) in delta
            .set
            .iter()
            .flat_map(|(id, d)| d.iter().map(move |d| (id, d)))
        {
            let ImageData::Color(image) = &image_delta.image;
            match image_delta.pos {
                None => {
                    self.textures.insert(
                        *id,
                        Texture {
                            size: image.size,
                            texels: image.pixels.clone(),
                            options: image_delta.options,
                        },
                    );
                }
                Some([x0, y0]) => {
                    if let Some(texture) = self.textures.get_mut(id) {
                        texture.options = image_delta.options;
                        for row in 0..image.size[1] {
                            let y = y0 + row;
                            if y >= texture.size[1] {
                                break;
                            }
                            for col in 0..image.size[0] {
                                let x = x0 + col;
                                if x < texture.size[0] {
                                    texture.texels[y * texture.size[0] + x] =
                                        image.pixels[row * image.size[0] + col];
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    /// Frees the textures a frame released.
    pub fn free_textures(&mut self, delta: &egui::TexturesDelta) {
        for id in &delta.free {
            self.textures.remove(id);
        }
    }

    /// Paints `primitives` (in points, at `pixels_per_point`) over a white image of
    /// `size_px`.
    pub fn paint(
        &self,
        primitives: &[ClippedPrimitive],
        pixels_per_point: f32,
        size_px: [u32; 2],
    ) -> RgbaImage {
        let [width, height] = [size_px[0] as usize, size_px[1] as usize];
        let mut triangles = Vec::new();
        for clipped in primitives {
            let Primitive::Mesh(mesh) = &clipped.primitive else {
                // Paint callbacks draw with the GPU; the explorer's views use none.
                continue;
            };
            let clip = scissor(&clipped.clip_rect, pixels_per_point, size_px);
            if clip[0] >= clip[2] || clip[1] >= clip[3] {
                continue;
            }
            let texture = self.textures.get(&mesh.texture_id);
            for corner in mesh.indices.chunks_exact(3) {
                let (Some(a), Some(b), Some(c)) = (
                    mesh.vertices.get(corner[0] as usize),
                    mesh.vertices.get(corner[1] as usize),
                    mesh.vertices.get(corner[2] as usize),
                ) else {
                    continue;
                };
                let vertices = [a, b, c];
                let fixed = vertices.map(|v| {
                    [v.pos.x, v.pos.y]
                        .map(|p| (f64::from(p * pixels_per_point) * SUBPIXEL as f64).round() as i64)
                });
                let lo = |k: usize| fixed.iter().map(|p| p[k]).min().unwrap_or(0);
                let hi = |k: usize| fixed.iter().map(|p| p[k]).max().unwrap_or(0);
                // Pixels whose centre (i + ½) can lie inside.
                let first = |v: i64| (v - SUBPIXEL / 2).div_euclid(SUBPIXEL);
                let bounds = [
                    first(lo(0)).max(clip[0]),
                    first(lo(1)).max(clip[1]),
                    (first(hi(0)) + 1).min(clip[2]),
                    (first(hi(1)) + 1).min(clip[3]),
                ];
                if bounds[0] < bounds[2] && bounds[1] < bounds[3] {
                    triangles.push(Triangle {
                        fixed,
                        vertices,
                        texture,
                        bounds,
                    });
                }
            }
        }
        let mut pixels = vec![255u8; width * height * 4];
        pixels
            .par_chunks_mut(width * 4 * BAND_ROWS)
            .enumerate()
            .for_each(|(band, rows)| {
                let y0 = (band * BAND_ROWS) as i64;
                let y1 = y0 + (rows.len() / (width * 4)) as i64;
                for triangle in &triangles {
                    if triangle.bounds[3] <= y0 || triangle.bounds[1] >= y1 {
                        continue;
                    }
                    rasterise(triangle, rows, width, y0, y1);
                }
            });
        RgbaImage::from_raw(size_px[0], size_px[1], pixels).unwrap_or_default()
    }
}

/// egui-wgpu's scissor rectangle in pixels: x0, y0, x1, y1.
fn scissor(clip: &egui::Rect, pixels_per_point: f32, size_px: [u32; 2]) -> [i64; 4] {
    let round = |v: f32| (v * pixels_per_point).round().max(0.0) as i64;
    let (w, h) = (i64::from(size_px[0]), i64::from(size_px[1]));
    let x0 = round(clip.min.x).min(w);
    let y0 = round(clip.min.y).min(h);
    [
        x0,
        y0,
        round(clip.max.x).clamp(x0, w),
        round(clip.max.y).clamp(y0, h),
    ]
}

/// Twice the signed area of (a, b, p), in sub-pixel units squared.
fn edge(a: [i64; 2], b: [i64; 2], p: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// Whether the edge a → b of a triangle with positive [`edge`] orientation is a top or a
/// left edge (y grows downwards): those own the pixels centred exactly on them.
fn top_left(a: [i64; 2], b: [i64; 2]) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    // With y down and the interior on the side where edge() > 0, a left edge runs upwards
    // (dy < 0) and a top edge runs rightwards along a constant y (dy == 0, dx > 0).
    dy < 0 || (dy == 0 && dx > 0)
}

fn rasterise(triangle: &Triangle, rows: &mut [u8], width: usize, band_y0: i64, band_y1: i64) {
    let [a, mut b, mut c] = triangle.fixed;
    let [va, mut vb, mut vc] = triangle.vertices;
    let mut area = edge(a, b, c);
    if area == 0 {
        return;
    }
    if area < 0 {
        std::mem::swap(&mut b, &mut c);
        std::mem::swap(&mut vb, &mut vc);
        area = -area;
    }
    let owns = [top_left(b, c), top_left(c, a), top_left(a, b)];
    let colour = |v: &Vertex| {
        let c = v.color;
        [c.r(), c.g(), c.b(), c.a()].map(|x| f32::from(x) / 255.0)
    };
    let colours = [colour(va), colour(vb), colour(vc)];
    let uvs = [va.uv, vb.uv, vc.uv];
    let inv_area = 1.0 / area as f64;
    let [x0, y0, x1, y1] = triangle.bounds;
    for y in y0.max(band_y0)..y1.min(band_y1) {
        let row = ((y - band_y0) as usize) * width * 4;
        let py = y * SUBPIXEL + SUBPIXEL / 2;
        for x in x0..x1 {
            let p = [x * SUBPIXEL + SUBPIXEL / 2, py];
            let w = [edge(b, c, p), edge(c, a, p), edge(a, b, p)];
            if (0..3).any(|k| w[k] < 0 || (w[k] == 0 && !owns[k])) {
                continue;
            }
            let l = w.map(|wk| (wk as f64 * inv_area) as f32);
            let mut src: [f32; 4] = std::array::from_fn(|k| {
                l[0] * colours[0][k] + l[1] * colours[1][k] + l[2] * colours[2][k]
            });
            if let Some(texture) = triangle.texture {
                let u = l[0] * uvs[0].x + l[1] * uvs[1].x + l[2] * uvs[2].x;
                let v = l[0] * uvs[0].y + l[1] * uvs[1].y + l[2] * uvs[2].y;
                let t = texture.sample(u, v);
                for k in 0..4 {
                    src[k] *= t[k];
                }
            }
            let at = row + (x as usize) * 4;
            let dst = &mut rows[at..at + 4];
            let d: [f32; 4] = std::array::from_fn(|k| f32::from(dst[k]) / 255.0);
            let out = [
                src[0] + d[0] * (1.0 - src[3]),
                src[1] + d[1] * (1.0 - src[3]),
                src[2] + d[2] * (1.0 - src[3]),
                src[3] * (1.0 - d[3]) + d[3],
            ];
            for k in 0..4 {
                dst[k] = (out[k].clamp(0.0, 1.0) * 255.0).round() as u8;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui::epaint::{Mesh, WHITE_UV};
    use egui::{Pos2, Rect};

    fn paint(meshes: Vec<(Rect, Mesh)>, renderer: &CpuRenderer, size: [u32; 2]) -> RgbaImage {
        let primitives: Vec<ClippedPrimitive> = meshes
            .into_iter()
            .map(|(clip_rect, mesh)| ClippedPrimitive {
                clip_rect,
                primitive: Primitive::Mesh(mesh),
            })
            .collect();
        renderer.paint(&primitives, 1.0, size)
    }

    fn everything(size: [u32; 2]) -> Rect {
        Rect::from_min_size(Pos2::ZERO, egui::vec2(size[0] as f32, size[1] as f32))
    }

    #[test]
    fn a_rectangle_covers_exactly_its_pixels_and_honours_the_clip() {
        let mut mesh = Mesh::default();
        mesh.add_colored_rect(
            Rect::from_min_max(Pos2::new(2.0, 3.0), Pos2::new(10.0, 7.0)),
            Color32::from_rgb(200, 10, 20),
        );
        let image = paint(
            vec![(everything([16, 12]), mesh.clone())],
            &CpuRenderer::new(),
            [16, 12],
        );
        for (x, y, p) in image.enumerate_pixels() {
            let inside = (2..10).contains(&x) && (3..7).contains(&y);
            let want = if inside { [200, 10, 20, 255] } else { [255; 4] };
            assert_eq!(p.0, want, "pixel {x},{y}");
        }
        let clip = Rect::from_min_max(Pos2::new(0.0, 0.0), Pos2::new(5.0, 12.0));
        let image = paint(vec![(clip, mesh)], &CpuRenderer::new(), [16, 12]);
        assert_eq!(image.get_pixel(4, 4).0, [200, 10, 20, 255]);
        assert_eq!(image.get_pixel(5, 4).0, [255; 4]);
    }

    #[test]
    fn shared_edges_are_blended_once() {
        // A half-transparent quad as two triangles: every pixel blends exactly once.
        let mut mesh = Mesh::default();
        mesh.add_colored_rect(
            Rect::from_min_max(Pos2::new(0.3, 0.3), Pos2::new(13.7, 9.1)),
            Color32::from_black_alpha(128),
        );
        let image = paint(
            vec![(everything([14, 10]), mesh)],
            &CpuRenderer::new(),
            [14, 10],
        );
        let mut values: Vec<u8> = image
            .enumerate_pixels()
            .filter(|(x, y, _)| (1..13).contains(x) && (1..9).contains(y))
            .map(|(_, _, p)| p.0[0])
            .collect();
        values.dedup();
        assert_eq!(values, vec![127], "premultiplied black at ½ over white");
    }

    #[test]
    fn textures_are_sampled_at_texel_centres() {
        let mut renderer = CpuRenderer::new();
        let id = TextureId::Managed(7);
        let image = egui::ColorImage::new(
            [2, 1],
            vec![Color32::from_rgb(0, 0, 0), Color32::from_rgb(255, 255, 255)],
        );
        let mut delta = egui::TexturesDelta::default();
        delta.set.insert(
            id,
            std::iter::once(egui::epaint::ImageDelta::full(
                image,
                TextureOptions::NEAREST,
            ))
            .collect(),
        );
        renderer.set_textures(&delta);
        let mut mesh = Mesh::with_texture(id);
        mesh.add_rect_with_uv(
            Rect::from_min_max(Pos2::new(0.0, 0.0), Pos2::new(4.0, 2.0)),
            Rect::from_min_max(Pos2::new(0.0, 0.0), Pos2::new(1.0, 1.0)),
            Color32::WHITE,
        );
        let out = paint(vec![(everything([4, 2]), mesh)], &renderer, [4, 2]);
        assert_eq!(out.get_pixel(0, 0).0, [0, 0, 0, 255]);
        assert_eq!(out.get_pixel(1, 1).0, [0, 0, 0, 255]);
        assert_eq!(out.get_pixel(2, 0).0, [255, 255, 255, 255]);
        assert_eq!(out.get_pixel(3, 1).0, [255, 255, 255, 255]);
        // An untextured mesh uses the font atlas's white texel: here no texture at all.
        let mut plain = Mesh::default();
        plain.add_colored_rect(
            Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
            Color32::RED,
        );
        assert_eq!(plain.vertices[0].uv, WHITE_UV);
    }
}
