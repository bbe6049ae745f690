//! Mesh objects: a closed triangle mesh read from an OBJ or STL file, centred on the
//! object's rotation centre (the origin of its file's coordinates). The contact of a ring
//! is where its ray leaves the mesh (MODEL.md §1): the outermost crossing, found by a BVH
//! ray cast (parry3d-f64) from outside the object back toward the origin.
//!
//! A mesh is checked when it is read: it must have triangles, finite vertices, no
//! zero-area triangle, every edge shared by exactly two triangles that run it in opposite
//! directions (closed and consistently wound), and the origin inside it (its winding
//! number there is 1). An inward-wound file is turned outward. Edges where the surface
//! folds by more than [`SHARP_EDGE_DEG`] are the mesh's edges for grasp validity (a
//! finely tessellated smooth surface has none).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::DVec3;
use parry3d_f64::query::{Ray, RayCullingMode};
use parry3d_f64::shape::TriMesh;

use super::shape::SurfaceHit;

/// Neighbouring faces whose normals differ by more than this form an edge of the object
/// (degrees): a cube's or an octahedron's edges, not a face's diagonal nor a smooth
/// surface's facets.
pub const SHARP_EDGE_DEG: f64 = 20.0;

/// Where a mesh's file comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MeshSource {
    /// A file on disk (the path as resolved against the preset's folder).
    File(PathBuf),
    /// A mesh compiled into the binary (its path under `presets/`).
    Bundled(String),
}

impl std::fmt::Display for MeshSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshSource::File(path) => write!(f, "{}", path.display()),
            MeshSource::Bundled(name) => write!(f, "bundled:{name}"),
        }
    }
}

/// A mesh that cannot be an object.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// The file could not be read or parsed.
    #[error("mesh {source_name}: cannot read it: {message}")]
    Read {
        /// The file.
        source_name: String,
        /// What the reader said.
        message: String,
    },
    /// The file's extension is neither .obj nor .stl.
    #[error("mesh {source_name}: unknown format; expected a .obj or .stl file")]
    Format {
        /// The file.
        source_name: String,
    },
    /// No triangles.
    #[error("mesh {source_name}: has no triangles")]
    Empty {
        /// The file.
        source_name: String,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("mesh {source_name}: vertex {vertex} is not finite ({value:?})")]
    NonFinite {
        /// The file.
        source_name: String,
        /// 0-based vertex index (in the file's order).
        vertex: usize,
        /// Its coordinates.
        value: [f64; 3],
    },
    /// A triangle has no area, so no normal.
    #[error("mesh {source_name}: triangle {triangle} has zero area")]
    Degenerate {
        /// The file.
        source_name: String,
        /// 0-based triangle index.
        triangle: usize,
    },
    /// An edge is not shared by exactly two oppositely wound triangles.
    #[error(
        "mesh {source_name}: not closed: the edge from {from_mm:?} to {to_mm:?} mm is used by {uses} triangle(s) ({problem}); a mesh object must be a closed, consistently wound surface"
    )]
    NotClosed {
        /// The file.
        source_name: String,
        /// One end of the edge (mm, after scale).
        from_mm: [f64; 3],
        /// The other end.
        to_mm: [f64; 3],
        /// How many triangles use it.
        uses: usize,
        /// What is wrong.
        problem: &'static str,
    },
    /// The rotation centre is not inside the mesh.
    #[error(
        "mesh {source_name}: the origin (the object's rotation centre) is {where_}; place the mesh so that (0, 0, 0) is inside it (winding number there {winding:.3})"
    )]
    OriginOutside {
        /// The file.
        source_name: String,
        /// "outside the mesh" or "on its surface".
        where_: &'static str,
        /// The winding number of the mesh around the origin.
        winding: f64,
    },
}

/// A closed triangle mesh object (mm, object frame).
#[derive(Clone)]
pub struct Mesh {
    /// Where the file comes from.
    pub source: MeshSource,
    /// The factor the file's coordinates were multiplied by to give mm.
    pub scale: f64,
    /// Vertices (mm), exact duplicates merged.
    pub vertices_mm: Vec<DVec3>,
    /// Triangles, wound counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Outward unit normal of each triangle.
    pub normals: Vec<DVec3>,
    /// The object's edges: segments (mm) where the surface folds by more than
    /// [`SHARP_EDGE_DEG`].
    pub sharp_edges_mm: Vec<[DVec3; 2]>,
    /// Largest distance of a vertex from the origin (mm).
    pub bounding_radius_mm: f64,
    /// Per triangle: its region between the object's edges (triangles joined across
    /// edges that are not sharp share one), numbered from 0.
    pub face_of_triangle: Vec<u32>,
    bvh: TriMesh,
}

impl std::fmt::Debug for Mesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mesh")
            .field("source", &self.source)
            .field("scale", &self.scale)
            .field("vertices", &self.vertices_mm.len())
            .field("triangles", &self.triangles.len())
            .field("sharp_edges", &self.sharp_edges_mm.len())
            .finish()
    }
}

/// Two meshes are equal when their geometry is (wherever their files are).
impl PartialEq for Mesh {
    fn eq(&self, other: &Self) -> bool {
        self.scale == other.scale
            && self.vertices_mm == other.vertices_mm
            && self.triangles == other.triangles
    }
}

/// Meshes compiled into the binary: (path under `presets/`, bytes).
pub const BUNDLED_MESHES: &[(&str, &[u8])] = &[(
    "meshes/octahedron.obj",
    include_bytes!("../../presets/meshes/octahedron.obj"),
)];

impl Mesh {
    /// Reads and checks the mesh named by `reference` in a preset whose folder is
    /// `preset_dir` (`None` for a bundled preset, whose meshes are bundled too). A
    /// reference `bundled:PATH` names a bundled mesh from any preset.
    pub fn load(reference: &str, preset_dir: Option<&Path>, scale: f64) -> Result<Self, MeshError> {
        let source = match (reference.strip_prefix("bundled:"), preset_dir) {
            (Some(name), _) => MeshSource::Bundled(name.to_owned()),
            (None, None) => MeshSource::Bundled(reference.to_owned()),
            (None, Some(dir)) => {
                // Resolved to an absolute path where it exists, so that a preset saved
                // elsewhere still finds it.
                let path = dir.join(reference);
                MeshSource::File(std::fs::canonicalize(&path).unwrap_or(path))
            }
        };
        let source_name = source.to_string();
        let bytes = match &source {
            MeshSource::File(path) => std::fs::read(path).map_err(|e| MeshError::Read {
                source_name: source_name.clone(),
                message: e.to_string(),
            })?,
            MeshSource::Bundled(name) => BUNDLED_MESHES
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, b)| b.to_vec())
                .ok_or_else(|| MeshError::Read {
                    source_name: source_name.clone(),
                    message: format!(
                        "no bundled mesh of that name (bundled: {})",
                        BUNDLED_MESHES
                            .iter()
                            .map(|(n, _)| *n)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                })?,
        };
        let extension = reference
            .rsplit('.')
            .next()
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        let (vertices, triangles) = match extension.as_str() {
            "obj" => read_obj(&bytes),
            "stl" => read_stl(&bytes),
            _ => {
                return Err(MeshError::Format { source_name });
            }
        }
        .map_err(|message| MeshError::Read {
            source_name: source_name.clone(),
            message,
        })?;
        Self::from_triangles(source, scale, &vertices, &triangles)
    }

    /// Checks and builds a mesh from vertices (file units) and triangles.
    pub fn from_triangles(
        source: MeshSource,
        scale: f64,
        vertices: &[[f64; 3]],
        triangles: &[[u32; 3]],
    ) -> Result<Self, MeshError> {
        let source_name = source.to_string();
        if triangles.is_empty() {
            return Err(MeshError::Empty { source_name });
        }
        if let Some((vertex, value)) = vertices
            .iter()
            .enumerate()
            .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
        {
            return Err(MeshError::NonFinite {
                source_name,
                vertex,
                value: *value,
            });
        }
        if triangles
            .iter()
            .flatten()
            .any(|&i| i as usize >= vertices.len())
        {
            return Err(MeshError::Read {
                source_name,
                message: "a triangle refers to a vertex that does not exist".into(),
            });
        }
        // Merge exact duplicates (STL stores every triangle's corners; OBJ groups may
        // repeat shared vertices) so that closedness is about positions.
        let mut index_of: HashMap<[u64; 3], u32> = HashMap::new();
        let mut vertices_mm = Vec::new();
        let mut remap = Vec::with_capacity(vertices.len());
        for v in vertices {
            let p = DVec3::from_array(*v) * scale;
            let key = p.to_array().map(|x| (x + 0.0).to_bits());
            let index = *index_of.entry(key).or_insert_with(|| {
                vertices_mm.push(p);
                (vertices_mm.len() - 1) as u32
            });
            remap.push(index);
        }
        let mut triangles: Vec<[u32; 3]> = triangles
            .iter()
            .map(|t| t.map(|i| remap[i as usize]))
            .collect();
        for (triangle, t) in triangles.iter().enumerate() {
            let [a, b, c] = t.map(|i| vertices_mm[i as usize]);
            let area2 = (b - a).cross(c - a).length();
            let size = (b - a).length().max((c - a).length());
            if area2.is_nan() || area2 <= 1e-12 * size * size {
                return Err(MeshError::Degenerate {
                    source_name,
                    triangle,
                });
            }
        }
        check_closed(&source_name, &vertices_mm, &triangles)?;
        let winding = winding_number_at_origin(&vertices_mm, &triangles);
        if winding < 0.0 {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        let winding = winding.abs();
        if (winding - 1.0).abs() > 1e-6 {
            return Err(MeshError::OriginOutside {
                source_name,
                where_: if winding < 0.25 {
                    "outside the mesh"
                } else {
                    "on its surface"
                },
                winding,
            });
        }
        let normals: Vec<DVec3> = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices_mm[i as usize]);
                (b - a).cross(c - a).normalize()
            })
            .collect();
        let sharp_edges_mm = sharp_edges(&vertices_mm, &triangles, &normals);
        let face_of_triangle = smooth_regions(&triangles, &normals);
        let bounding_radius_mm = vertices_mm.iter().map(|v| v.length()).fold(0.0, f64::max);
        let bvh = TriMesh::new(
            vertices_mm
                .iter()
                .map(|v| parry3d_f64::math::Vector::new(v.x, v.y, v.z))
                .collect(),
            triangles.clone(),
        )
        .map_err(|e| MeshError::Read {
            source_name: source.to_string(),
            message: format!("{e:?}"),
        })?;
        Ok(Self {
            source,
            scale,
            vertices_mm,
            triangles,
            normals,
            sharp_edges_mm,
            bounding_radius_mm,
            face_of_triangle,
            bvh,
        })
    }

    /// Where the ray t·`direction` (t > 0, `direction` non-zero) from the origin leaves
    /// the mesh: its outermost crossing, with that triangle's outward normal. `None` only
    /// if the ray slips between triangles even with the tolerant fallback (not for a mesh
    /// that passed the checks, in exact arithmetic).
    pub fn ray_cast(&self, direction: DVec3) -> Option<SurfaceHit> {
        let d = direction.normalize();
        let far_mm = 2.0 * self.bounding_radius_mm + 1.0;
        let start = d * far_mm;
        let ray = Ray::new(
            parry3d_f64::math::Vector::new(start.x, start.y, start.z),
            parry3d_f64::math::Vector::new(-d.x, -d.y, -d.z),
        );
        let (t, triangle) = match self.bvh.cast_local_ray_with_culling(
            &ray,
            far_mm,
            RayCullingMode::IgnoreBackfaces,
        ) {
            Some(hit) => (hit.time_of_impact, hit.subshape as usize),
            None => self.brute_force_outermost(d)?,
        };
        Some(SurfaceHit {
            point_mm: d * (far_mm - t),
            normal: self.normals[triangle],
            face: self.face_of_triangle[triangle],
        })
    }

    /// The outermost crossing by testing every triangle, edges included with a small
    /// tolerance (a ray exactly along an edge or through a vertex).
    fn brute_force_outermost(&self, d: DVec3) -> Option<(f64, usize)> {
        let far_mm = 2.0 * self.bounding_radius_mm + 1.0;
        let mut best: Option<(f64, usize)> = None;
        for (index, t) in self.triangles.iter().enumerate() {
            if self.normals[index].dot(d) <= 0.0 {
                continue;
            }
            let [a, b, c] = t.map(|i| self.vertices_mm[i as usize]);
            // Where the line t·d meets the triangle's plane, and its barycentrics there.
            let n = (b - a).cross(c - a);
            let s = n.dot(a) / n.dot(d);
            if s <= 0.0 {
                continue;
            }
            let p = d * s;
            let area = n.length_squared();
            let u = (c - b).cross(p - b).dot(n) / area;
            let v = (a - c).cross(p - c).dot(n) / area;
            let w = 1.0 - u - v;
            let tolerance = -1e-9;
            if u >= tolerance && v >= tolerance && w >= tolerance {
                let t_from_far = far_mm - s;
                if best.is_none_or(|(bt, _)| t_from_far < bt) {
                    best = Some((t_from_far, index));
                }
            }
        }
        best
    }

    /// Distance (mm) from a point on the surface (object frame) to the nearest of the
    /// object's edges; `None` when the mesh has none (a smooth surface).
    pub fn edge_distance_mm(&self, point_mm: DVec3) -> Option<f64> {
        self.sharp_edges_mm
            .iter()
            .map(|[a, b]| {
                let ab = *b - *a;
                let t = ((point_mm - *a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
                (point_mm - (*a + ab * t)).length()
            })
            .reduce(f64::min)
    }
}

/// Every undirected edge must be used exactly twice, once in each direction.
fn check_closed(
    source_name: &str,
    vertices_mm: &[DVec3],
    triangles: &[[u32; 3]],
) -> Result<(), MeshError> {
    let mut uses: HashMap<(u32, u32), (usize, usize)> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let entry = uses.entry((a.min(b), a.max(b))).or_default();
            if a < b {
                entry.0 += 1;
            } else {
                entry.1 += 1;
            }
        }
    }
    let mut bad: Vec<_> = uses
        .iter()
        .filter(|(_, (forward, backward))| !(*forward == 1 && *backward == 1))
        .collect();
    bad.sort();
    match bad.first() {
        None => Ok(()),
        Some(((a, b), (forward, backward))) => Err(MeshError::NotClosed {
            source_name: source_name.to_owned(),
            from_mm: vertices_mm[*a as usize].to_array(),
            to_mm: vertices_mm[*b as usize].to_array(),
            uses: forward + backward,
            problem: if forward + backward == 2 {
                "its two triangles are wound the same way"
            } else if forward + backward < 2 {
                "a hole: the surface is open there"
            } else {
                "more than two triangles meet there"
            },
        }),
    }
}

/// The generalised winding number of the closed mesh around the origin: the sum of the
/// triangles' signed solid angles (Van Oosterom and Strackee) over 4π; 1 inside an
/// outward-wound mesh, 0 outside, −1 inside an inward-wound one.
fn winding_number_at_origin(vertices_mm: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    let total: f64 = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices_mm[i as usize]);
            let (la, lb, lc) = (a.length(), b.length(), c.length());
            let numerator = a.dot(b.cross(c));
            let denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
            2.0 * numerator.atan2(denominator)
        })
        .sum();
    total / (4.0 * std::f64::consts::PI)
}

/// Edges whose two faces' normals differ by more than [`SHARP_EDGE_DEG`].
fn sharp_edges(
    vertices_mm: &[DVec3],
    triangles: &[[u32; 3]],
    normals: &[DVec3],
) -> Vec<[DVec3; 2]> {
    let mut faces_of: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (index, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            faces_of
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push(index);
        }
    }
    let cos_limit = SHARP_EDGE_DEG.to_radians().cos();
    let mut edges: Vec<_> = faces_of
        .into_iter()
        .filter(|(_, faces)| {
            faces.len() == 2 && normals[faces[0]].dot(normals[faces[1]]) < cos_limit
        })
        .map(|((a, b), _)| (a, b))
        .collect();
    edges.sort();
    edges
        .into_iter()
        .map(|(a, b)| [vertices_mm[a as usize], vertices_mm[b as usize]])
        .collect()
}

/// Vertices (file units) and triangles as a reader gives them.
type RawMesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Per triangle the region it belongs to: triangles sharing an edge that is not sharp
/// (normals within [`SHARP_EDGE_DEG`]) are one region (union–find).
fn smooth_regions(triangles: &[[u32; 3]], normals: &[DVec3]) -> Vec<u32> {
    let mut parent: Vec<usize> = (0..triangles.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut first_of: HashMap<(u32, u32), usize> = HashMap::new();
    let cos_limit = SHARP_EDGE_DEG.to_radians().cos();
    for (index, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            match first_of.entry((a.min(b), a.max(b))) {
                std::collections::hash_map::Entry::Vacant(slot) => {
                    slot.insert(index);
                }
                std::collections::hash_map::Entry::Occupied(other) => {
                    let other = *other.get();
                    if normals[index].dot(normals[other]) >= cos_limit {
                        let (x, y) = (root(&mut parent, index), root(&mut parent, other));
                        parent[x] = y;
                    }
                }
            }
        }
    }
    let mut number: HashMap<usize, u32> = HashMap::new();
    (0..triangles.len())
        .map(|i| {
            let r = root(&mut parent, i);
            let next = number.len() as u32;
            *number.entry(r).or_insert(next)
        })
        .collect()
}

fn read_obj(bytes: &[u8]) -> Result<RawMesh, String> {
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _materials) =
        tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
        .map_err(|e| e.to_string())?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for model in models {
        let offset = vertices.len() as u32;
        vertices.extend(
            model
                .mesh
                .positions
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]]),
        );
        triangles.extend(
            model
                .mesh
                .indices
                .chunks_exact(3)
                .map(|t| [t[0] + offset, t[1] + offset, t[2] + offset]),
        );
    }
    Ok((vertices, triangles))
}

fn read_stl(bytes: &[u8]) -> Result<RawMesh, String> {
    let mesh = stl_io::read_stl(&mut std::io::Cursor::new(bytes)).map_err(|e| e.to_string())?;
    let vertices = mesh.vertices.iter().map(|v| v.0.map(f64::from)).collect();
    let triangles = mesh
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| i as u32))
        .collect();
    Ok((vertices, triangles))
}
