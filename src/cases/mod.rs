//! Generated verification cases (the paper's protocol, §4.1–4.3): nominal sheet-metal decks,
//! "measured" scans made by a known smooth field, tessellated 2× finer, with noise/hole/crop
//! variants, and a skin + rail assembly joined by B31 welds. Pure: returns bytes and arrays.

pub mod damage;
pub mod deck_out;
pub mod field;
pub mod from_deck;
pub mod run;
pub mod shapes;

pub use damage::Damage;
pub use deck_out::{PartSpec, Weld};
pub use field::{FieldShape, KnownField};
pub use shapes::ShellMesh;

/// Which generated part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CaseKind {
    BeadPanel,
    HatRail,
    BentBracket,
    Assembly,
    /// A flat 450 × 390 mm plate of triangles (S3) with a bump that leaves its corners in place.
    BumpPlate,
    /// The bent bracket's legs folded sharply (no bend radius), quads.
    SharpBracket,
}

/// How the scan differs from the clean, complete target surface.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ScanVariant {
    /// Gaussian noise along the scan normal, σ in mm.
    pub noise_sigma: f64,
    /// Cut a few round holes (unmeasured spots) out of the scan.
    pub holes: bool,
    /// Crop a strip of the border (the last `crop` mm in +x).
    pub crop: f64,
    /// Shift the whole scan by this many mm along x (a large lateral shift, paper Fig. A.20).
    pub shift_x: f64,
    /// Press a dent smaller than the element size into the scan (paper Fig. A.18): radius
    /// 0.4 h, depth 0.5 mm, in the panel's flat right-hand part.
    pub dent: bool,
    /// Cropped borders, unmeasured spots, outliers and debris, each with its size.
    pub damage: Damage,
    pub seed: u64,
}

/// A generated case: the deck, the nominal parts, the field, and the scan triangles.
#[derive(Debug, Clone)]
pub struct Case {
    pub kind: CaseKind,
    pub parts: Vec<PartSpec>,
    pub welds: Vec<Weld>,
    pub deck: String,
    pub field: KnownField,
    /// Known displacement of every node (model order) when the target was made by an FE
    /// solve rather than by `field` (the assembly, as the paper did).
    pub fe_truth: Option<Vec<[f64; 3]>>,
    /// Element sets that face the scan.
    pub measured: Vec<String>,
    pub scan_coords: Vec<[f64; 3]>,
    pub scan_tris: Vec<[u32; 3]>,
}

impl Case {
    /// The known deformed position of every node of part `p` (dense order).
    pub fn target_coords(&self, p: usize) -> Vec<[f64; 3]> {
        let start: usize = self.parts[..p].iter().map(|q| q.mesh.coords.len()).sum();
        self.parts[p]
            .mesh
            .coords
            .iter()
            .enumerate()
            .map(|(i, &c)| match &self.fe_truth {
                Some(u) => [c[0] + u[start + i][0], c[1] + u[start + i][1], c[2] + u[start + i][2]],
                None => self.field.apply(c),
            })
            .collect()
    }

    /// The scan-to-model of the model at its known deformed positions against the scan: no
    /// morph of this mesh can do better between its nodes.
    pub fn scan_to_model_floor(&self) -> crate::morph::scan_to_model::ScanToModel {
        use crate::morph::scan_to_model::{node_regions, scan_to_model, ModelIndex};
        let model = self.fe_model();
        let truth: Vec<[f64; 3]> = (0..self.parts.len()).flat_map(|p| self.target_coords(p)).collect();
        let faces: Vec<Vec<u32>> = model.elements.iter().flat_map(|e| e.shell_faces()).collect();
        let h = crate::morph::mesh_info::median_edge(&truth, &faces);
        let scan = twinmorph_geom::TriMesh { vertices: self.scan_coords.clone(), faces: self.scan_tris.clone() };
        let points: Vec<[f64; 3]> = scan.vertices.iter().zip(scan.used_vertices()).filter(|(_, u)| *u).map(|(p, _)| *p).collect();
        scan_to_model(&points, 1, &truth, &ModelIndex::new(&truth, &faces, points.len()), &node_regions(&truth, &faces), h)
    }

    pub fn scan_stl(&self) -> Vec<u8> {
        deck_out::stl_binary(&self.scan_coords, &self.scan_tris)
    }
}

fn part_mesh(kind: CaseKind, h: f64) -> ShellMesh {
    match kind {
        CaseKind::BeadPanel => shapes::bead_panel(h),
        CaseKind::HatRail => shapes::hat_rail(h),
        CaseKind::BentBracket => shapes::bent_bracket(h),
        CaseKind::Assembly => skin(h),
        CaseKind::SharpBracket => shapes::sharp_bracket(h),
        CaseKind::BumpPlate => {
            let (nu, nv) = (((450.0 / h).round() as usize).max(2), ((390.0 / h).round() as usize).max(2));
            shapes::grid(nu, nv, |u, v| [450.0 * u, 390.0 * v, 0.0]).triangulated()
        }
    }
}

fn skin_divisions(h: f64) -> (usize, usize) {
    (((300.0 / h).round() as usize).max(2), ((200.0 / h).round() as usize).max(2))
}

/// The assembly's skin: 300 × 200 mm, crowned (R 1500) across y.
fn skin_grid(nu: usize, nv: usize) -> ShellMesh {
    shapes::grid(nu, nv, |u, v| {
        let y = -100.0 + 200.0 * v;
        [300.0 * u, y, 1.5 - y * y / (2.0 * 1500.0)]
    })
}

fn skin(h: f64) -> ShellMesh {
    let (nu, nv) = skin_divisions(h);
    skin_grid(nu, nv)
}

/// The inner rail of the assembly: the hat rail turned over, flanges 1.5 mm under the skin.
/// FE elements plus scan triangles that [`generate`] makes at element size `h`, estimated
/// from the size-5 mesh (counts scale with 1/h²), so that a tiny `h` is refused, not allocated.
pub fn estimated_cells(kind: CaseKind, h: f64) -> f64 {
    let base = part_mesh(kind, 5.0).faces.len() + if kind == CaseKind::Assembly { inner_rail(5.0).faces.len() } else { 0 };
    // the scan: half the element size, quads split in two → 8 triangles per element
    base as f64 * (5.0 / h).powi(2) * 9.0
}

fn inner_rail(h: f64) -> ShellMesh {
    let mut m = shapes::hat_rail(h);
    m.map_coords(|[x, y, z]| [x, y, -z - y * y / (2.0 * 1500.0)]);
    m
}

/// Element size `h` (mm) of the FE mesh; the scan is tessellated at `h / 2`.
pub fn generate(kind: CaseKind, h: f64, variant: ScanVariant) -> Case {
    let mut parts = vec![PartSpec {
        elset: match kind {
            CaseKind::Assembly => "SKIN".into(),
            _ => "PART".into(),
        },
        mesh: part_mesh(kind, h),
        thickness: if kind == CaseKind::Assembly { 0.8 } else { 1.0 },
    }];
    let mut welds = Vec::new();
    if kind == CaseKind::Assembly {
        let rail = inner_rail(h);
        welds = weld_points(&parts[0].mesh, &rail, 30.0);
        parts.push(PartSpec { elset: "INNER".into(), mesh: rail, thickness: 1.2 });
    }
    let all: Vec<[f64; 3]> = parts.iter().flat_map(|p| p.mesh.coords.iter().copied()).collect();
    let mut field = KnownField::for_points(&all, 3.0);
    if kind == CaseKind::BumpPlate {
        field.shape = FieldShape::Bump;
        field.amplitude = 8.0;
    }
    let title = format!("{kind:?} (generated verification case, h = {h} mm)");
    let deck = deck_out::write_deck(&title, &parts, &welds);

    let mut case = Case {
        kind,
        measured: vec![parts[0].elset.clone()],
        parts,
        welds,
        deck,
        field,
        fe_truth: None,
        scan_coords: vec![],
        scan_tris: vec![],
    };
    let (fine, mut coords) = if kind == CaseKind::Assembly {
        assembly_target(&mut case, h)
    } else {
        // The scan: the part at half the element size, deformed by the field.
        let fine = part_mesh(kind, h / 2.0).triangulated();
        let coords = fine.coords.iter().map(|&c| field.apply(c)).collect();
        (fine, coords)
    };
    let mut tris: Vec<[u32; 3]> = fine.faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
    if variant.dent {
        let (c, r) = ([60.0, -20.0], 0.4 * h);
        let centre = case.field.apply([c[0], c[1], 0.0]);
        for p in &mut coords {
            let d2 = (p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2);
            p[2] -= 0.5 * (-d2 / (r * r)).exp();
        }
    }
    if variant.shift_x != 0.0 {
        for p in &mut coords {
            p[0] += variant.shift_x;
        }
    }
    if variant.noise_sigma > 0.0 {
        add_normal_noise(&mut coords, &tris, variant.noise_sigma, variant.seed);
    }
    if variant.holes || variant.crop > 0.0 {
        let (lo, hi) = (field.lo, field.hi);
        let spots = [
            [lo[0] + 0.3 * (hi[0] - lo[0]), lo[1] + 0.7 * (hi[1] - lo[1])],
            [lo[0] + 0.7 * (hi[0] - lo[0]), lo[1] + 0.3 * (hi[1] - lo[1])],
        ];
        let radius = 2.0 * h;
        let xmax = hi[0] - variant.crop;
        tris.retain(|t| {
            let c = centroid(&coords, t);
            let in_hole = variant.holes && spots.iter().any(|s| (c[0] - s[0]).powi(2) + (c[1] - s[1]).powi(2) < radius * radius);
            let cropped = variant.crop > 0.0 && c[0] > xmax;
            !in_hole && !cropped
        });
    }
    if !variant.damage.is_none() {
        damage::apply(&fine.coords, &mut coords, &mut tris, &variant.damage, variant.seed);
    }
    case.scan_coords = coords;
    case.scan_tris = tris;
    case
}

/// The assembly's target as the paper made it: an FE solve of the nominal assembly (skin
/// perimeter moved by the known field, everything else free, the rail carried by the welds).
/// Its scan is the deformed skin at half the element size, bilinearly interpolated.
fn assembly_target(case: &mut Case, h: f64) -> (ShellMesh, Vec<[f64; 3]>) {
    use twinmorph_builtin::case::{NodeBc, StaticCase};
    let model = case.fe_model();
    let skin = &case.parts[0].mesh;
    let (nu, nv) = skin_divisions(h);
    let on_edge = |k: usize| {
        let (i, j) = (k % (nu + 1), k / (nu + 1));
        i == 0 || j == 0 || i == nu || j == nv
    };
    let bcs = (0..skin.coords.len())
        .filter(|&k| on_edge(k))
        .map(|k| (k as u32, NodeBc::translation(case.field.displacement(skin.coords[k]))))
        .collect();
    let u = twinmorph_builtin::engine::Engine::new(1)
        .solve(&model, &StaticCase { bcs, forces: vec![] })
        .map(|s| s.translations())
        .unwrap_or_else(|e| panic!("generating the assembly target failed: {e}"));
    let fine = skin_grid(2 * nu, 2 * nv).triangulated();
    let coarse = |i: usize, j: usize| j * (nu + 1) + i;
    let mut coords = Vec::with_capacity(fine.coords.len());
    for (k, c) in fine.coords.iter().enumerate() {
        let (fi, fj) = (k % (2 * nu + 1), k / (2 * nu + 1));
        let (i0, j0) = (fi / 2, fj / 2);
        let (i1, j1) = (fi.div_ceil(2), fj.div_ceil(2));
        let mut d = [0.0; 3];
        for (i, j) in [(i0, j0), (i1, j0), (i0, j1), (i1, j1)] {
            for a in 0..3 {
                d[a] += 0.25 * u[coarse(i, j)][a];
            }
        }
        coords.push([c[0] + d[0], c[1] + d[1], c[2] + d[2]]);
    }
    case.fe_truth = Some(u);
    (fine, coords)
}

fn centroid(c: &[[f64; 3]], t: &[u32; 3]) -> [f64; 3] {
    let mut s = [0.0; 3];
    for &i in t {
        for k in 0..3 {
            s[k] += c[i as usize][k] / 3.0;
        }
    }
    s
}

fn add_normal_noise(coords: &mut [[f64; 3]], tris: &[[u32; 3]], sigma: f64, seed: u64) {
    let mut normals = vec![[0.0; 3]; coords.len()];
    for t in tris {
        let [a, b, c] = [coords[t[0] as usize], coords[t[1] as usize], coords[t[2] as usize]];
        let n = twinmorph_geom::vec::cross(twinmorph_geom::vec::sub(b, a), twinmorph_geom::vec::sub(c, a));
        for &i in t {
            for k in 0..3 {
                normals[i as usize][k] += n[k];
            }
        }
    }
    let mut rng = deck_out::Rng::new(seed);
    for (p, n) in coords.iter_mut().zip(&normals) {
        let n = field::normalize(*n);
        let d = sigma * rng.gaussian();
        for k in 0..3 {
            p[k] += d * n[k];
        }
    }
}

/// Welds every `pitch` mm along both flange centre lines of the rail, to the nearest skin node.
fn weld_points(skin: &ShellMesh, rail: &ShellMesh, pitch: f64) -> Vec<Weld> {
    let mut welds = Vec::new();
    for yc in [-45.0, 45.0] {
        let mut x = pitch / 2.0;
        while x < 300.0 {
            let near = |m: &ShellMesh, z_ok: &dyn Fn(f64) -> bool| {
                m.coords
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| z_ok(c[2]))
                    .min_by(|(_, a), (_, b)| {
                        let da = (a[0] - x).powi(2) + (a[1] - yc).powi(2);
                        let db = (b[0] - x).powi(2) + (b[1] - yc).powi(2);
                        da.total_cmp(&db)
                    })
                    .map(|(i, _)| i as u32)
            };
            if let (Some(a), Some(b)) = (near(skin, &|_| true), near(rail, &|z| z > -3.0)) {
                welds.push(Weld { pa: 0, a, pb: 1, b });
            }
            x += pitch;
        }
    }
    welds
}

impl Case {
    /// The case as the solvers see it (same ids and order as the written deck), without
    /// going through the deck parser: node ids are [`deck_out::node_id`], one shell property
    /// per part, B31 welds with a 5.3 mm square section (the area of a Ø6 weld
    /// nugget; ccx 2.20 refuses CIRC on linear beams), steel.
    pub fn fe_model(&self) -> twinmorph_solver_api::FeModel {
        use twinmorph_solver_api::*;
        let mut m = FeModel {
            materials: vec![Material {
                name: "STEEL".into(),
                young: Some(210_000.0),
                poisson: Some(0.3),
                other_behaviours: vec!["*DENSITY".into()],
            }],
            ..Default::default()
        };
        let mut base = Vec::new();
        for (pi, p) in self.parts.iter().enumerate() {
            base.push(m.coords.len() as u32);
            m.properties.push(Property::Shell {
                thickness: p.thickness,
                material: Some(0),
                offset: 0.0,
                opaque: false,
                elset: p.elset.clone(),
            });
            for (i, c) in p.mesh.coords.iter().enumerate() {
                m.node_ids.push(deck_out::node_id(pi, i as u32));
                m.coords.push(*c);
            }
            for (k, f) in p.mesh.faces.iter().enumerate() {
                let type_name = if f.len() == 4 { "S4R" } else { "S3" };
                m.elements.push(Element {
                    id: deck_out::node_id(pi, k as u32),
                    type_name: type_name.into(),
                    family: ElementFamily::of(type_name),
                    nodes: f.iter().map(|&v| base[pi] + v).collect(),
                    property: Some(pi as u32),
                });
            }
        }
        if !self.welds.is_empty() {
            m.properties.push(Property::Beam {
                profile: BeamProfile::Rect { a: 5.3, b: 5.3 },
                material: Some(0),
                orientation: Some([1.0, 0.0, 0.0]),
                elset: "WELDS".into(),
            });
            let prop = (m.properties.len() - 1) as u32;
            for (k, w) in self.welds.iter().enumerate() {
                m.elements.push(Element {
                    id: 900_001 + k as i64,
                    type_name: "B31".into(),
                    family: ElementFamily::Beam2,
                    nodes: vec![base[w.pa] + w.a, base[w.pb] + w.b],
                    property: Some(prop),
                });
            }
        }
        m
    }

    /// Per element of [`Case::fe_model`]: does it belong to a measured set?
    pub fn measured_elements(&self) -> Vec<bool> {
        let mut out = Vec::new();
        for p in &self.parts {
            let measured = self.measured.contains(&p.elset);
            out.extend(std::iter::repeat_n(measured, p.mesh.faces.len()));
        }
        out.extend(std::iter::repeat_n(false, self.welds.len()));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_are_well_formed() {
        for kind in
            [CaseKind::BeadPanel, CaseKind::HatRail, CaseKind::BentBracket, CaseKind::Assembly, CaseKind::BumpPlate, CaseKind::SharpBracket]
        {
            let case = generate(kind, 6.0, ScanVariant::default());
            for p in &case.parts {
                assert!(p.mesh.faces.iter().all(|f| f.iter().all(|&i| (i as usize) < p.mesh.coords.len())));
                assert!(p.mesh.faces.len() > 10, "{kind:?}");
            }
            assert!(case.scan_tris.len() >= 3 * case.parts[0].mesh.faces.len(), "{kind:?}: scan not finer");
            assert!(case.deck.contains("*STEP"));
        }
    }

    #[test]
    fn bead_panel_has_one_hole_and_merged_seam() {
        let m = shapes::bead_panel(5.0);
        // Euler characteristic of a disc with one hole is 0: V - E + F = 0.
        let mut edges = std::collections::HashSet::new();
        for f in &m.faces {
            for k in 0..f.len() {
                let (a, b) = (f[k], f[(k + 1) % f.len()]);
                edges.insert((a.min(b), a.max(b)));
            }
        }
        let chi = m.coords.len() as i64 - edges.len() as i64 + m.faces.len() as i64;
        assert_eq!(chi, 0);
    }

    #[test]
    fn assembly_has_welds_on_both_flanges() {
        let case = generate(CaseKind::Assembly, 6.0, ScanVariant::default());
        assert!(case.welds.len() >= 18, "{}", case.welds.len());
        for w in &case.welds {
            let a = case.parts[0].mesh.coords[w.a as usize];
            let b = case.parts[1].mesh.coords[w.b as usize];
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            assert!(d < 6.0, "weld too long: {d}");
        }
    }
}
