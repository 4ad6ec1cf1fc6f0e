//! Garments: a grid of particles, its springs and its attachment to the body or the world.
//!
//! Particle `p = r·C + c` sits at row `r` (0 = top: waist or pinned edge) and column `c`. Springs
//! are built from this topology: warp (`p`, `p+C`) and weft (`p`, `p+1`) for tension, both
//! diagonals for shear, two-apart along warp and weft for bending. A skirt is a tube: column
//! `C−1` joins column 0 with the same springs as everywhere else (no seam).
//!
//! Stiffness is a property of the sheet, not of the mesh: a spring of rest length `L` standing
//! for a strip of width `w` gets `k = S·w/L` (exact for tension on a square grid), a shear
//! diagonal pair in a `hx × hy` cell `k = G·d²/(2·hx·hy)` (the cell's shear energy), a bend
//! spring `k = B·w/L`. Changing the resolution changes the look, not the material.
//!
//! Every garment is cut from flat fabric: its *pattern* (the fabric laid out without strain)
//! gives the springs' rest lengths, the particles' areas and the texture coordinates, while the
//! *placement* (`Cloth::rest`) is where the particles start on the body. For a skirt, a sheet or
//! a ti leaf the two agree; a pāʻū is gathered, so its waist is shorter than its fabric and the
//! compressed weft springs buckle into folds by themselves. Garments of several pieces (layers,
//! leaves) are pieces of one grid shape laid end to end in the index space: the stencil families
//! stay families, and slots that would join two pieces have `k = 0`.

use crate::sim::springs::{SpringFamily, SpringKind, SpringList, Springs};
use crate::sim::Real;

/// Which frame pinned particles follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchor {
    /// Pinned particles stay where they are in the world.
    World,
    /// Pinned particles ride with the pelvis frame (`body::Frame::pelvis`).
    Pelvis,
}

/// Where a garment worn at the waist hangs: a ring at the waist, a hem (leaf tips) below it,
/// the cloth between them a straight cone where placed. One place for what skirt, pāʻū and
/// ti-leaf specs share (`garment.waist_radius`, `hem_radius`, `length`, `waist_height`), so
/// fitting ([`GarmentSpec::waist_mut`]) and validation read the same fields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TubeGeometry {
    /// Waist ring (a ti-leaf band; a pāʻū's inner layer) radius, m.
    pub waist_radius: Real,
    /// Hem (leaf tip) radius where placed, m (larger than the waist flares; a pāʻū's fabric
    /// then hangs as it likes).
    pub hem_radius: Real,
    /// Length from waist to hem along the cloth, m.
    pub length: Real,
    /// Height of the waist ring above the pelvis joint, along the pelvis' up axis, m.
    pub waist_height: Real,
}

impl Default for TubeGeometry {
    fn default() -> Self {
        TubeGeometry {
            waist_radius: 0.15,
            hem_radius: 0.34,
            length: 0.55,
            waist_height: 0.08,
        }
    }
}

impl TubeGeometry {
    /// Radii and length positive (`garment` names the garment in the error: "skirt", ...).
    fn check_lengths(&self, garment: &str) -> Result<(), GarmentError> {
        positive(&format!("{garment} waist_radius"), self.waist_radius)?;
        positive(&format!("{garment} hem_radius"), self.hem_radius)?;
        positive(&format!("{garment} length"), self.length)
    }

    /// The flare `hem_radius − waist_radius`, which must be shorter than the length.
    fn flare(&self, garment: &str) -> Result<Real, GarmentError> {
        let dr = self.hem_radius - self.waist_radius;
        if dr.abs() >= self.length {
            return Err(GarmentError::Invalid(format!(
                "{garment} flare |hem_radius - waist_radius| = {} must be shorter than its \
                 length {}",
                dr.abs(),
                self.length
            )));
        }
        Ok(dr)
    }
}

/// A skirt: a tube from a waist ring to a hem.
#[derive(Clone, Debug, PartialEq)]
pub struct SkirtSpec {
    /// Particles around (≥ 3).
    pub columns: usize,
    /// Rows from waist to hem, including the waist ring (≥ 2).
    pub rows: usize,
    /// Waist ring, hem and length.
    pub tube: TubeGeometry,
}

impl Default for SkirtSpec {
    fn default() -> Self {
        SkirtSpec {
            columns: 48,
            rows: 20,
            tube: TubeGeometry::default(),
        }
    }
}

/// A pāʻū: fabric `fullness` times the waist, gathered onto an elastic waist, in 1–3 layers.
#[derive(Clone, Debug, PartialEq)]
pub struct PauSpec {
    /// Particles around each layer (≥ 8).
    pub columns: usize,
    /// Rows from waist to hem, including the waist ring (≥ 2).
    pub rows: usize,
    /// The inner layer's waist ring and hem, and the length.
    pub tube: TubeGeometry,
    /// Fabric width over the inner waist's circumference, [1, 6] (2–3 for a real pāʻū). Every
    /// layer is cut from the same width (as a pāʻū's panels are), so outer layers, on a longer
    /// waist, are gathered a little less, and every layer has the same fabric cells.
    pub fullness: Real,
    /// Layers, 1–3.
    pub layers: usize,
    /// Radial distance between neighbouring layers at the waist and where placed, m.
    pub layer_spacing: Real,
}

impl Default for PauSpec {
    fn default() -> Self {
        PauSpec {
            columns: 48,
            rows: 20,
            tube: TubeGeometry::default(),
            fullness: 2.5,
            layers: 2,
            layer_spacing: 0.035,
        }
    }
}

/// Particles across one ti leaf: its two edges. A leaf folds freely along its length (no bend
/// spring across, as a real leaf along its midrib), and a 3.5 cm spacing across keeps the
/// stability bound near the skirt's (a third particle would halve the substep).
pub const LEAF_COLUMNS: usize = 2;

/// A ti-leaf skirt: `strips` narrow leaves hanging from a band, free to swing apart.
#[derive(Clone, Debug, PartialEq)]
pub struct TiLeafSpec {
    /// Leaves around the band (≥ 1); they must fit side by side on it.
    pub strips: usize,
    /// Width of a leaf, m.
    pub strip_width: Real,
    /// Rows from band to tip, including the pinned top (≥ 2).
    pub rows: usize,
    /// The band (`waist_radius`, `waist_height`), the leaf tips where placed (`hem_radius`)
    /// and the leaf length.
    pub tube: TubeGeometry,
}

impl Default for TiLeafSpec {
    fn default() -> Self {
        TiLeafSpec {
            strips: 24,
            strip_width: 0.035,
            rows: 20,
            tube: TubeGeometry {
                hem_radius: 0.30,
                ..TubeGeometry::default()
            },
        }
    }
}

/// Which sheet particles are pinned.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Pins {
    /// The two top corners.
    TopCorners,
    /// The whole top row.
    TopRow,
    /// None (a free sheet).
    None,
    /// Explicit particle indices.
    Indices(Vec<usize>),
}

/// A rectangular sheet.
#[derive(Clone, Debug, PartialEq)]
pub struct SheetSpec {
    /// Particles along a row (≥ 2).
    pub columns: usize,
    /// Rows (≥ 1).
    pub rows: usize,
    /// Width along `u`, m.
    pub width: Real,
    /// Height along `v`, m.
    pub height: Real,
    /// Position of particle 0 (top-left corner).
    pub origin: [Real; 3],
    /// Unit direction of increasing column.
    pub u: [Real; 3],
    /// Unit direction of increasing row.
    pub v: [Real; 3],
    /// Pinned particles.
    pub pins: Pins,
    /// Frame the pins follow.
    pub anchor: Anchor,
}

impl SheetSpec {
    /// A vertical sheet in the x–z plane, top edge at height `top`, pinned at its top corners.
    pub fn hanging(columns: usize, rows: usize, width: Real, height: Real, top: Real) -> Self {
        SheetSpec {
            columns,
            rows,
            width,
            height,
            origin: [-width / 2.0, 0.0, top],
            u: [1.0, 0.0, 0.0],
            v: [0.0, 0.0, -1.0],
            pins: Pins::TopCorners,
            anchor: Anchor::World,
        }
    }
}

/// A garment to build.
#[derive(Clone, Debug, PartialEq)]
pub enum GarmentSpec {
    /// A skirt on the pelvis.
    Skirt(SkirtSpec),
    /// A sheet.
    Sheet(SheetSpec),
    /// A gathered, layered pāʻū on the pelvis.
    Pau(PauSpec),
    /// A ti-leaf skirt on the pelvis.
    TiLeaf(TiLeafSpec),
    /// Several sheets of one grid shape (layers for tests and studies); `layer_gap` is the
    /// smallest distance between the first particles of neighbouring sheets.
    Sheets(Vec<SheetSpec>),
}

impl GarmentSpec {
    /// Where a garment worn at the waist hangs (`None` for sheets).
    pub fn waist(&self) -> Option<&TubeGeometry> {
        match self {
            GarmentSpec::Skirt(s) => Some(&s.tube),
            GarmentSpec::Pau(s) => Some(&s.tube),
            GarmentSpec::TiLeaf(s) => Some(&s.tube),
            GarmentSpec::Sheet(_) | GarmentSpec::Sheets(_) => None,
        }
    }

    /// Where a garment worn at the waist hangs, to fit it (`None` for sheets).
    pub fn waist_mut(&mut self) -> Option<&mut TubeGeometry> {
        match self {
            GarmentSpec::Skirt(s) => Some(&mut s.tube),
            GarmentSpec::Pau(s) => Some(&mut s.tube),
            GarmentSpec::TiLeaf(s) => Some(&mut s.tube),
            GarmentSpec::Sheet(_) | GarmentSpec::Sheets(_) => None,
        }
    }

    /// The `garment.type` name.
    pub fn type_name(&self) -> &'static str {
        match self {
            GarmentSpec::Skirt(_) => "skirt",
            GarmentSpec::Sheet(_) => "sheet",
            GarmentSpec::Pau(_) => "pau",
            GarmentSpec::TiLeaf(_) => "ti_leaf",
            GarmentSpec::Sheets(_) => "sheets",
        }
    }
}

/// Errors building a garment.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GarmentError {
    /// A dimension out of range.
    #[error("garment: {0}")]
    Invalid(String),
}

/// A built garment: topology and rest state. Positions of pinned particles are local to the
/// anchor frame; free particles start at `rest` mapped through the anchor frame too.
#[derive(Clone, Debug)]
pub struct Cloth {
    /// Grid rows of the index layout (a sheet's rows; a skirt's columns around).
    pub rows: usize,
    /// Grid columns of the index layout (particle `p = row·columns + column`).
    pub columns: usize,
    /// True for a tube (the last grid row joins the first; a skirt's grid rows run around).
    pub wrap: bool,
    /// Rest position of each particle in the anchor frame.
    pub rest: Vec<[Real; 3]>,
    /// Area each particle stands for, m².
    pub area: Vec<Real>,
    /// Pinned flag per particle.
    pub pinned: Vec<bool>,
    /// Frame the pinned particles follow.
    pub anchor: Anchor,
    /// Springs with geometric factors (constants set later from parameters).
    pub springs: Springs,
    /// Triangles of the surface (counter-clockwise seen from outside for a skirt).
    pub triangles: Vec<[u32; 3]>,
    /// Each particle in the fabric laid out without strain (what rest lengths and areas are
    /// measured on; equal to `rest` except for a gathered garment), m.
    pub pattern: Vec<[Real; 3]>,
    /// Texture coordinates `(u, v)` of each particle in its piece's fabric, each in [0, 1]:
    /// `u` across (around a tube, across a leaf or sheet), `v` down from the waist or top edge.
    pub uv: Vec<[Real; 2]>,
    /// Pieces (layers, leaves) laid end to end: particle `p` is in piece `p / piece_len`.
    pub pieces: usize,
    /// Particles per piece.
    pub piece_len: usize,
    /// Distance between neighbouring layers where they are placed (a pāʻū's layer spacing),
    /// m; `None` when the garment has no layers (one piece, or leaves side by side).
    pub layer_gap: Option<Real>,
}

impl Cloth {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.rest.len()
    }

    /// True when the garment has no particles.
    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    /// Total area, m².
    pub fn total_area(&self) -> Real {
        self.area.iter().sum()
    }

    /// Build a garment.
    pub fn build(spec: &GarmentSpec) -> Result<Cloth, GarmentError> {
        match spec {
            GarmentSpec::Skirt(s) => build_skirt(s),
            GarmentSpec::Sheet(s) => build_sheet(s),
            GarmentSpec::Pau(s) => build_pau(s),
            GarmentSpec::TiLeaf(s) => build_ti_leaf(s),
            GarmentSpec::Sheets(s) => {
                let pieces = s.iter().map(build_sheet).collect::<Result<Vec<_>, _>>()?;
                let gap = s
                    .windows(2)
                    .map(|w| dist(w[0].origin, w[1].origin))
                    .reduce(Real::min);
                concat(pieces, gap)
            }
        }
    }

    /// Place the layers from the body outwards: after the body has pushed the inner layers out
    /// (`Simulation::reset_on_body`), each free particle of layer `k ≥ 1` is moved out along its
    /// placement's radial direction (in `frame`, the anchor frame) until it is at least the
    /// layer gap outside the same particle of layer `k − 1`, so the layers start separated.
    /// Garments without layers are left alone.
    pub fn separate_layers(&self, frame: &crate::sim::Frame, x: [&mut [Real]; 3]) {
        let Some(gap) = self.layer_gap else { return };
        let [x, y, z] = x;
        let m = self.piece_len;
        let ax = frame.axes;
        for p in m..self.len() {
            if self.pinned[p] {
                continue;
            }
            let (lx, ly) = (self.rest[p][0], self.rest[p][1]);
            let h = (lx * lx + ly * ly).sqrt();
            if h <= 0.0 {
                continue;
            }
            let d = [0, 1, 2].map(|k| (lx * ax[0][k] + ly * ax[1][k]) / h);
            let radial = |i: usize, x: &[Real], y: &[Real], z: &[Real]| {
                (x[i] - frame.origin[0]) * d[0]
                    + (y[i] - frame.origin[1]) * d[1]
                    + (z[i] - frame.origin[2]) * d[2]
            };
            let short = radial(p - m, x, y, z) + gap - radial(p, x, y, z);
            if short > 0.0 {
                x[p] += short * d[0];
                y[p] += short * d[1];
                z[p] += short * d[2];
            }
        }
    }

    /// Grid coordinates `(a, b)` of particle `p` inside its piece (`a` = grid row: around a
    /// tube, across a leaf, down a sheet; `b` = grid column), for topological neighbourhoods.
    pub fn grid_coords(&self, p: usize) -> (usize, usize) {
        let q = p % self.piece_len.max(1);
        (q / self.columns, q % self.columns)
    }
}

fn positive(name: &str, v: Real) -> Result<(), GarmentError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(GarmentError::Invalid(format!(
            "{name} must be a positive length, got {v}"
        )))
    }
}

fn build_skirt(s: &SkirtSpec) -> Result<Cloth, GarmentError> {
    if s.columns < 3 || s.columns > 1024 {
        return Err(GarmentError::Invalid(format!(
            "skirt columns must be 3..=1024, got {}",
            s.columns
        )));
    }
    if s.rows < 2 || s.rows > 1024 {
        return Err(GarmentError::Invalid(format!(
            "skirt rows must be 2..=1024, got {}",
            s.rows
        )));
    }
    let g = &s.tube;
    g.check_lengths("skirt")?;
    let dr = g.flare("skirt")?;
    let drop = (g.length * g.length - dr * dr).sqrt();
    let (c, r) = (s.columns, s.rows);
    // Index layout: around-major (p = around·rows + down), so 32 consecutive particles are a
    // narrow vertical strip and the broad phase's tile boxes stay small; the around direction
    // wraps (the grid's rows wrap).
    let mut rest = Vec::with_capacity(c * r);
    for col in 0..c {
        let a = std::f32::consts::TAU * col as Real / c as Real;
        for row in 0..r {
            let t = row as Real / (r - 1) as Real;
            let rad = g.waist_radius + t * dr;
            let z = g.waist_height - t * drop;
            rest.push([rad * a.cos(), rad * a.sin(), z]);
        }
    }
    let pinned = (0..c * r).map(|p| p % r == 0).collect();
    let pattern = rest.clone();
    let mut cloth = grid_cloth(c, r, Wrap::Rows, rest, &pattern, pinned, Anchor::Pelvis);
    cloth.uv = tube_uv(c, r);
    Ok(cloth)
}

/// `u` around (column / columns), `v` down, for an around-major tube.
fn tube_uv(c: usize, r: usize) -> Vec<[Real; 2]> {
    (0..c * r)
        .map(|p| {
            [
                (p / r) as Real / c as Real,
                (p % r) as Real / (r - 1) as Real,
            ]
        })
        .collect()
}

fn check_count(name: &str, v: usize, lo: usize, hi: usize) -> Result<(), GarmentError> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(GarmentError::Invalid(format!(
            "{name} must be {lo}..={hi}, got {v}"
        )))
    }
}

fn build_pau(s: &PauSpec) -> Result<Cloth, GarmentError> {
    check_count("pau columns", s.columns, 8, 1024)?;
    check_count("pau rows", s.rows, 2, 1024)?;
    check_count("pau layers", s.layers, 1, 3)?;
    let g = &s.tube;
    g.check_lengths("pau")?;
    if !(s.fullness.is_finite() && (1.0..=6.0).contains(&s.fullness)) {
        return Err(GarmentError::Invalid(format!(
            "pau fullness must be in [1, 6] (fabric width over the waist; below 1 the fabric \
             cannot close around the waist), got {}",
            s.fullness
        )));
    }
    if s.layers > 1 {
        positive("pau layer_spacing", s.layer_spacing)?;
    }
    let dr = g.flare("pau")?;
    // Every layer is cut from fabric `fullness` times the inner waist: the outer layer's waist
    // must be shorter than that, and no layer is placed wider than its fabric (the flare is
    // cut down where the outer layer's hem would need more).
    let fabric_radius = s.fullness * g.waist_radius;
    let outer = (s.layers - 1) as Real * s.layer_spacing;
    if g.waist_radius + outer > fabric_radius {
        return Err(GarmentError::Invalid(format!(
            "pau: the outer layer's waist (radius {} m) is longer than its fabric (fullness {} \
             × the inner waist {} m); raise garment.fullness or lower garment.layers or \
             garment.layer_spacing",
            g.waist_radius + outer,
            s.fullness,
            g.waist_radius
        )));
    }
    let dr = dr.min(fabric_radius - outer - g.waist_radius);
    let drop = (g.length * g.length - dr * dr).sqrt();
    let (c, r) = (s.columns, s.rows);
    let mut pieces = Vec::with_capacity(s.layers);
    for layer in 0..s.layers {
        let out = layer as Real * s.layer_spacing;
        let rw = g.waist_radius + out;
        // The fabric laid flat and closed into a tube: a cylinder of its own circumference,
        // the same for every layer.
        let rf = s.fullness * g.waist_radius;
        let mut rest = Vec::with_capacity(c * r);
        let mut pattern = Vec::with_capacity(c * r);
        for col in 0..c {
            let a = std::f32::consts::TAU * col as Real / c as Real;
            // A 1 mm seed of folds four columns long (the shortest fold the bend springs
            // allow), so the gathered waist buckles the same way every run.
            let seed = 0.001 * (a * c as Real / 4.0).sin();
            for row in 0..r {
                let t = row as Real / (r - 1) as Real;
                let rad = rw + t * dr + seed * t.min(0.25) * 4.0;
                let z = g.waist_height - t * drop;
                rest.push([rad * a.cos(), rad * a.sin(), z]);
                pattern.push([rf * a.cos(), rf * a.sin(), -t * g.length]);
            }
        }
        let pinned = (0..c * r).map(|p| p % r == 0).collect();
        let mut piece = grid_cloth(c, r, Wrap::Rows, rest, &pattern, pinned, Anchor::Pelvis);
        piece.uv = tube_uv(c, r);
        pieces.push(piece);
    }
    let gap = (s.layers > 1).then_some(s.layer_spacing);
    let mut cloth = concat(pieces, gap)?;
    // Gathered fabric rests compressed: its springs buckle (`springs` module docs).
    cloth.springs.buckles = true;
    Ok(cloth)
}

fn build_ti_leaf(s: &TiLeafSpec) -> Result<Cloth, GarmentError> {
    check_count("ti_leaf strips", s.strips, 1, 512)?;
    check_count("ti_leaf rows", s.rows, 2, 1024)?;
    positive("ti_leaf strip_width", s.strip_width)?;
    let g = &s.tube;
    g.check_lengths("ti_leaf")?;
    let band = std::f32::consts::TAU * g.waist_radius;
    let used = s.strips as Real * s.strip_width;
    if used > band {
        return Err(GarmentError::Invalid(format!(
            "ti_leaf strips: {} leaves of {} m need {used} m of band, more than the waist's \
             2π·{} = {band} m; at most {} fit",
            s.strips,
            s.strip_width,
            g.waist_radius,
            (band / s.strip_width).floor()
        )));
    }
    let dr = g.flare("ti_leaf")?;
    let drop = (g.length * g.length - dr * dr).sqrt();
    let (j, r) = (LEAF_COLUMNS, s.rows);
    let mut pieces = Vec::with_capacity(s.strips);
    for k in 0..s.strips {
        let th = std::f32::consts::TAU * k as Real / s.strips as Real;
        let (er, et) = ([th.cos(), th.sin()], [-th.sin(), th.cos()]);
        // Each leaf is flat: its placement is its pattern (an isometric embedding).
        let mut rest = Vec::with_capacity(j * r);
        for across in 0..j {
            let w = (across as Real / (j - 1) as Real - 0.5) * s.strip_width;
            for row in 0..r {
                let t = row as Real / (r - 1) as Real;
                let rad = g.waist_radius + t * dr;
                rest.push([
                    rad * er[0] + w * et[0],
                    rad * er[1] + w * et[1],
                    g.waist_height - t * drop,
                ]);
            }
        }
        let pinned = (0..j * r).map(|p| p % r == 0).collect();
        let pattern = rest.clone();
        let mut piece = grid_cloth(j, r, Wrap::None, rest, &pattern, pinned, Anchor::Pelvis);
        piece.uv = (0..j * r)
            .map(|p| {
                [
                    (p / r) as Real / (j - 1) as Real,
                    (p % r) as Real / (r - 1) as Real,
                ]
            })
            .collect();
        pieces.push(piece);
    }
    concat(pieces, None)
}

/// Pieces of one grid shape laid end to end: families merged (slots that would join two pieces
/// get `k = 0`), index lists and triangles shifted.
fn concat(pieces: Vec<Cloth>, gap: Option<Real>) -> Result<Cloth, GarmentError> {
    let mut it = pieces.into_iter();
    let Some(mut all) = it.next() else {
        return Err(GarmentError::Invalid(
            "a garment needs at least one piece".into(),
        ));
    };
    let m = all.len();
    for (k, piece) in it.enumerate() {
        let base = (k + 1) * m;
        let offsets = |c: &Cloth| {
            c.springs
                .families
                .iter()
                .map(|f| f.offset)
                .collect::<Vec<_>>()
        };
        if piece.len() != m || offsets(&piece) != offsets(&all) {
            return Err(GarmentError::Invalid(
                "garment pieces must share one grid shape".into(),
            ));
        }
        for (fa, fp) in all.springs.families.iter_mut().zip(&piece.springs.families) {
            // Slots from the previous piece's tail into this piece: no spring.
            let pad = base - fa.len();
            fa.rest.extend(std::iter::repeat_n(1.0, pad));
            for v in [&mut fa.factor, &mut fa.k, &mut fa.c] {
                v.extend(std::iter::repeat_n(0.0, pad));
            }
            fa.rest.extend_from_slice(&fp.rest);
            fa.factor.extend_from_slice(&fp.factor);
            fa.k.extend_from_slice(&fp.k);
            fa.c.extend_from_slice(&fp.c);
        }
        let (la, lp) = (&mut all.springs.list, &piece.springs.list);
        la.i.extend(lp.i.iter().map(|&i| i + base as u32));
        la.j.extend(lp.j.iter().map(|&j| j + base as u32));
        la.kind.extend_from_slice(&lp.kind);
        la.rest.extend_from_slice(&lp.rest);
        la.factor.extend_from_slice(&lp.factor);
        la.k.extend_from_slice(&lp.k);
        la.c.extend_from_slice(&lp.c);
        la.compression.extend_from_slice(&lp.compression);
        all.triangles
            .extend(piece.triangles.iter().map(|t| t.map(|v| v + base as u32)));
        all.rest.extend_from_slice(&piece.rest);
        all.area.extend_from_slice(&piece.area);
        all.pinned.extend_from_slice(&piece.pinned);
        all.uv.extend_from_slice(&piece.uv);
        all.pattern.extend_from_slice(&piece.pattern);
        all.pieces += 1;
    }
    all.piece_len = m;
    all.layer_gap = gap;
    Ok(all)
}

fn build_sheet(s: &SheetSpec) -> Result<Cloth, GarmentError> {
    if s.columns < 2 || s.columns > 4096 {
        return Err(GarmentError::Invalid(format!(
            "sheet columns must be 2..=4096, got {}",
            s.columns
        )));
    }
    if s.rows == 0 || s.rows > 4096 {
        return Err(GarmentError::Invalid(format!(
            "sheet rows must be 1..=4096, got {}",
            s.rows
        )));
    }
    positive("sheet width", s.width)?;
    if s.rows > 1 {
        positive("sheet height", s.height)?;
    }
    let (c, r) = (s.columns, s.rows);
    let hx = s.width / (c - 1) as Real;
    let hy = if r > 1 {
        s.height / (r - 1) as Real
    } else {
        0.0
    };
    let mut rest = Vec::with_capacity(c * r);
    for row in 0..r {
        for col in 0..c {
            let (a, b) = (col as Real * hx, row as Real * hy);
            rest.push([
                s.origin[0] + a * s.u[0] + b * s.v[0],
                s.origin[1] + a * s.u[1] + b * s.v[1],
                s.origin[2] + a * s.u[2] + b * s.v[2],
            ]);
        }
    }
    let mut pinned = vec![false; c * r];
    match &s.pins {
        Pins::TopCorners => {
            pinned[0] = true;
            pinned[c - 1] = true;
        }
        Pins::TopRow => pinned[..c].iter_mut().for_each(|p| *p = true),
        Pins::None => {}
        Pins::Indices(ix) => {
            for &i in ix {
                if i >= c * r {
                    return Err(GarmentError::Invalid(format!(
                        "pinned index {i} outside the sheet's {} particles",
                        c * r
                    )));
                }
                pinned[i] = true;
            }
        }
    }
    let pattern = rest.clone();
    let mut cloth = grid_cloth(r, c, Wrap::None, rest, &pattern, pinned, s.anchor);
    cloth.uv = (0..c * r)
        .map(|p| {
            let v = if r > 1 {
                (p / c) as Real / (r - 1) as Real
            } else {
                0.0
            };
            [(p % c) as Real / (c - 1) as Real, v]
        })
        .collect();
    Ok(cloth)
}

fn dist(a: [Real; 3], b: [Real; 3]) -> Real {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Which grid direction closes on itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Wrap {
    None,
    Rows,
}

/// A grid's shape and its fabric: neighbours (wrapping where it closes) and local spacings.
struct Grid<'a> {
    rows: usize,
    cols: usize,
    wrap: Wrap,
    /// The fabric's flat pattern: rest lengths, spacings and areas come from it.
    rest: &'a [[Real; 3]],
}

impl Grid<'_> {
    fn id(&self, r: usize, c: usize) -> usize {
        r * self.cols + c
    }

    /// Column `c + d`; None past an edge.
    fn col_step(&self, c: usize, d: isize) -> Option<usize> {
        let cc = c as isize + d;
        (cc >= 0 && (cc as usize) < self.cols).then_some(cc as usize)
    }

    /// Row `r + d`; None past an edge, wrapping where the grid closes.
    fn row_step(&self, r: usize, d: usize) -> Option<usize> {
        if self.wrap == Wrap::Rows {
            Some((r + d) % self.rows)
        } else {
            (r + d < self.rows).then_some(r + d)
        }
    }

    fn dist(&self, p: usize, q: usize) -> Real {
        dist(self.rest[p], self.rest[q])
    }

    /// Spacing along the row around a particle (averaged over the available neighbours).
    fn hspace(&self, r: usize, c: usize) -> Real {
        let (mut s, mut k) = (0.0, 0.0);
        for d in [-1isize, 1] {
            if let Some(cc) = self.col_step(c, d) {
                s += self.dist(self.id(r, c), self.id(r, cc));
                k += 1.0;
            }
        }
        if k > 0.0 {
            s / k
        } else {
            0.0
        }
    }

    /// Spacing along the column around a particle (the row's spacing for a one-row grid).
    fn vspace(&self, r: usize, c: usize) -> Real {
        let (mut s, mut k) = (0.0, 0.0);
        let prev = if r > 0 {
            Some(r - 1)
        } else if self.wrap == Wrap::Rows {
            Some(self.rows - 1)
        } else {
            None
        };
        for rr in [prev, self.row_step(r, 1)].into_iter().flatten() {
            s += self.dist(self.id(r, c), self.id(rr, c));
            k += 1.0;
        }
        if k > 0.0 {
            s / k
        } else {
            self.hspace(r, c)
        }
    }

    /// The width a spring of `kind` along (dr, ·) stands for, over its rest length `l0`: the
    /// strip's width (rows' spacing along a row, columns' along a column); shear by area.
    fn factor(
        &self,
        kind: SpringKind,
        dr: usize,
        (r, c): (usize, usize),
        q: usize,
        l0: Real,
    ) -> Real {
        let (rr, cc) = (q / self.cols, q % self.cols);
        let hx = 0.5 * (self.hspace(r, c) + self.hspace(rr, cc));
        let hy = 0.5 * (self.vspace(r, c) + self.vspace(rr, cc));
        match (kind, dr) {
            (SpringKind::Shear, _) => {
                if hx * hy > 0.0 {
                    l0 * l0 / (2.0 * hx * hy)
                } else {
                    0.0
                }
            }
            (_, 0) => {
                if self.rows > 1 {
                    hy / l0
                } else {
                    1.0
                }
            }
            _ => hx / l0,
        }
    }

    /// One stencil's family (springs at its offset); the seam's springs go to `list`.
    fn family(
        &self,
        (dr, dc, kind): (usize, isize, SpringKind),
        list: &mut SpringList,
    ) -> Option<SpringFamily> {
        let n = self.rows * self.cols;
        let offset = (dr * self.cols) as isize + dc;
        if offset <= 0 || offset as usize >= n {
            return None;
        }
        let offset = offset as usize;
        let len = n - offset;
        let mut fam = SpringFamily {
            offset,
            kind: Some(kind),
            rest: vec![1.0; len],
            factor: vec![0.0; len],
            k: vec![0.0; len],
            c: vec![0.0; len],
            compression: 1.0,
        };
        for p in 0..n {
            let (r, c) = (p / self.cols, p % self.cols);
            let Some(rr) = self.row_step(r, dr) else {
                continue;
            };
            let Some(cc) = self.col_step(c, dc) else {
                continue;
            };
            let q = self.id(rr, cc);
            let l0 = if q == p { 0.0 } else { self.dist(p, q) };
            if l0 <= 0.0 {
                continue;
            }
            let factor = self.factor(kind, dr, (r, c), q, l0);
            if q == p + offset {
                fam.rest[p] = l0;
                fam.factor[p] = factor;
            } else {
                // A tube's seam (the wrap): not at the family's offset.
                list.i.push(p as u32);
                list.j.push(q as u32);
                list.kind.push(kind);
                list.rest.push(l0);
                list.factor.push(factor);
                list.k.push(0.0);
                list.c.push(0.0);
                list.compression.push(1.0);
            }
        }
        Some(fam)
    }

    /// Areas (each quad's split equally among its 4 corners) and the mesh's triangles.
    fn areas(&self) -> (Vec<Real>, Vec<[u32; 3]>) {
        let (rows, rest) = (self.rows, self.rest);
        let mut area = vec![0.0; rows * self.cols];
        let mut triangles = Vec::new();
        let quad_rows = if self.wrap == Wrap::Rows {
            rows
        } else {
            rows.saturating_sub(1)
        };
        for r in 0..quad_rows {
            let r1 = (r + 1) % rows;
            for c in 0..self.cols {
                let Some(c1) = self.col_step(c, 1) else {
                    continue;
                };
                let (a, b, d, e) = (
                    self.id(r, c),
                    self.id(r, c1),
                    self.id(r1, c),
                    self.id(r1, c1),
                );
                // Average of the two triangulations: exact for planar quads, symmetric otherwise.
                let t1 = tri_area(rest[a], rest[d], rest[b]) + tri_area(rest[b], rest[d], rest[e]);
                let t2 = tri_area(rest[a], rest[d], rest[e]) + tri_area(rest[a], rest[e], rest[b]);
                let quad = 0.5 * (t1 + t2);
                for v in [a, b, d, e] {
                    area[v] += quad / 4.0;
                }
                triangles.push([a as u32, d as u32, b as u32]);
                triangles.push([b as u32, d as u32, e as u32]);
            }
        }
        if rows == 1 {
            // A one-row garment: a strip; give each particle its share of a nominal strip.
            let h = if self.cols > 1 {
                dist(rest[0], rest[1])
            } else {
                0.01
            };
            area.iter_mut().for_each(|a| *a = h * h);
        }
        (area, triangles)
    }
}

/// Springs, areas and triangles of a grid (`rows × cols`, row-major indices): rest lengths,
/// spacings and areas from the fabric's `pattern`, `placement` where the particles start.
fn grid_cloth(
    rows: usize,
    cols: usize,
    wrap: Wrap,
    placement: Vec<[Real; 3]>,
    pattern: &[[Real; 3]],
    pinned: Vec<bool>,
    anchor: Anchor,
) -> Cloth {
    let grid = Grid {
        rows,
        cols,
        wrap,
        rest: pattern,
    };
    let n = rows * cols;
    // Each stencil: (row step, column step, kind).
    let stencils: [(usize, isize, SpringKind); 6] = [
        (0, 1, SpringKind::Stretch),
        (1, 0, SpringKind::Stretch),
        (1, 1, SpringKind::Shear),
        (1, -1, SpringKind::Shear),
        (0, 2, SpringKind::Bend),
        (2, 0, SpringKind::Bend),
    ];
    let mut list = SpringList::default();
    let families = stencils
        .into_iter()
        .filter_map(|st| grid.family(st, &mut list))
        .collect();
    let (area, triangles) = grid.areas();
    Cloth {
        rows,
        columns: cols,
        wrap: wrap == Wrap::Rows,
        rest: placement,
        area,
        pinned,
        anchor,
        springs: Springs {
            families,
            list,
            buckles: false,
        },
        triangles,
        pattern: pattern.to_vec(),
        uv: vec![[0.0; 2]; n],
        pieces: 1,
        piece_len: n,
        layer_gap: None,
    }
}

fn tri_area(a: [Real; 3], b: [Real; 3], c: [Real; 3]) -> Real {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let x = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    0.5 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sheet_has_the_expected_spring_counts() {
        let (c, r) = (5usize, 4usize);
        let cloth = Cloth::build(&GarmentSpec::Sheet(SheetSpec::hanging(
            c, r, 1.0, 0.75, 1.0,
        )))
        .unwrap();
        let sp = &cloth.springs;
        assert_eq!(
            sp.count_kind(SpringKind::Stretch),
            (c - 1) * r + c * (r - 1)
        );
        assert_eq!(sp.count_kind(SpringKind::Shear), 2 * (c - 1) * (r - 1));
        assert_eq!(sp.count_kind(SpringKind::Bend), (c - 2) * r + c * (r - 2));
        assert!((cloth.total_area() - 0.75).abs() < 1e-5);
        assert_eq!(cloth.pinned.iter().filter(|p| **p).count(), 2);
        assert_eq!(cloth.triangles.len(), 2 * (c - 1) * (r - 1));
    }

    #[test]
    fn square_sheet_tension_factor_is_one() {
        // Square cells: a tension spring's factor w/L is 1, a shear diagonal's d²/(2 hx hy) is 1.
        let cloth =
            Cloth::build(&GarmentSpec::Sheet(SheetSpec::hanging(4, 4, 0.3, 0.3, 1.0))).unwrap();
        let interior = &cloth.springs.families[0];
        assert!((interior.factor[5] - 1.0).abs() < 1e-5);
        let shear = cloth
            .springs
            .families
            .iter()
            .find(|f| f.kind == Some(SpringKind::Shear))
            .unwrap();
        assert!((shear.factor[5] - 1.0).abs() < 1e-4);
    }

    #[test]
    fn skirt_wraps_without_a_seam() {
        let spec = SkirtSpec {
            columns: 12,
            rows: 5,
            ..Default::default()
        };
        let cloth = Cloth::build(&GarmentSpec::Skirt(spec)).unwrap();
        let (c, r) = (12, 5);
        // Every particle has the same number of tension and shear springs as its row neighbours.
        assert_eq!(
            cloth.springs.count_kind(SpringKind::Stretch),
            c * r + c * (r - 1)
        );
        assert_eq!(cloth.springs.count_kind(SpringKind::Shear), 2 * c * (r - 1));
        assert_eq!(
            cloth.springs.count_kind(SpringKind::Bend),
            c * r + c * (r - 2)
        );
        assert_eq!(cloth.triangles.len(), 2 * c * (r - 1));
        assert_eq!(cloth.pinned.iter().filter(|p| **p).count(), c);
        // Seam springs have the same rest lengths as their row.
        // Particles are around-major: the seam joins around index c−1 (particles (c−1)·r + k)
        // to around index 0.
        let l = &cloth.springs.list;
        assert!(!l.i.is_empty());
        let around = cloth
            .springs
            .families
            .iter()
            .find(|f| f.offset == r)
            .unwrap();
        let seam0 = (0..l.i.len())
            .find(|&s| l.i[s] == ((c - 1) * r) as u32 && l.j[s] == 0)
            .unwrap();
        assert!((around.rest[0] - l.rest[seam0]).abs() < 1e-6);
    }

    #[test]
    fn bad_sizes_are_rejected_with_the_field_named() {
        let e = Cloth::build(&GarmentSpec::Skirt(SkirtSpec {
            columns: 2,
            ..Default::default()
        }))
        .unwrap_err();
        assert!(e.to_string().contains("columns"));
        let e = Cloth::build(&GarmentSpec::Skirt(SkirtSpec {
            tube: TubeGeometry {
                length: 0.1,
                hem_radius: 0.5,
                ..Default::default()
            },
            ..Default::default()
        }))
        .unwrap_err();
        assert!(e.to_string().contains("flare"));
        let e = Cloth::build(&GarmentSpec::Sheet(SheetSpec {
            width: Real::NAN,
            ..SheetSpec::hanging(3, 3, 1.0, 1.0, 1.0)
        }))
        .unwrap_err();
        assert!(e.to_string().contains("width"));
    }

    #[test]
    fn one_row_garment_builds() {
        let mut s = SheetSpec::hanging(6, 1, 0.5, 0.0, 1.0);
        s.pins = Pins::Indices(vec![0]);
        let cloth = Cloth::build(&GarmentSpec::Sheet(s)).unwrap();
        assert_eq!(cloth.springs.count_kind(SpringKind::Stretch), 5);
        assert!(cloth.area.iter().all(|a| *a > 0.0));
    }

    /// Spring forces of `cloth` with every particle at `pos`, largest magnitude.
    fn max_spring_force(cloth: &Cloth, pos: &[[Real; 3]]) -> Real {
        use crate::sim::springs::StateView;
        let n = cloth.len();
        let mut springs = cloth.springs.clone();
        springs.set_stiffness([2000.0, 50.0, 1.0], 0.0, &vec![1e-3; n]);
        let (x, y, z): (Vec<_>, Vec<_>, Vec<_>) = (
            pos.iter().map(|p| p[0]).collect(),
            pos.iter().map(|p| p[1]).collect(),
            pos.iter().map(|p| p[2]).collect(),
        );
        let zero = vec![0.0; n];
        let state = StateView::at_rest(&x, &y, &z, &zero);
        let [fx, fy, fz] = crate::sim::forces::spring_forces(&springs, state);
        (0..n)
            .map(|i| (fx[i] * fx[i] + fy[i] * fy[i] + fz[i] * fz[i]).sqrt())
            .fold(0.0, Real::max)
    }

    /// Every existing spring as (i, j, rest length).
    fn all_springs(cloth: &Cloth) -> Vec<(usize, usize, Real, SpringKind)> {
        let mut out = Vec::new();
        for f in &cloth.springs.families {
            for p in 0..f.len() {
                if f.factor[p] > 0.0 {
                    out.push((p, p + f.offset, f.rest[p], f.kind.unwrap()));
                }
            }
        }
        let l = &cloth.springs.list;
        for s in 0..l.i.len() {
            out.push((l.i[s] as usize, l.j[s] as usize, l.rest[s], l.kind[s]));
        }
        out
    }

    #[test]
    fn pau_springs_rest_on_the_ungathered_fabric() {
        let spec = PauSpec {
            columns: 16,
            rows: 6,
            layers: 3,
            ..Default::default()
        };
        let cloth = Cloth::build(&GarmentSpec::Pau(spec.clone())).unwrap();
        let (c, r) = (spec.columns, spec.rows);
        assert_eq!(cloth.len(), 3 * c * r);
        assert_eq!((cloth.pieces, cloth.piece_len), (3, c * r));
        // The fabric at rest: no spring pulls or pushes.
        assert!(max_spring_force(&cloth, &cloth.pattern) < 1e-3);
        // Every layer has exactly the springs of a lone tube, none joins two layers.
        let tube = Cloth::build(&GarmentSpec::Skirt(SkirtSpec {
            columns: c,
            rows: r,
            ..Default::default()
        }))
        .unwrap();
        for k in SpringKind::ALL {
            assert_eq!(cloth.springs.count_kind(k), 3 * tube.springs.count_kind(k));
        }
        let springs = all_springs(&cloth);
        assert!(springs.iter().all(|s| s.0 / (c * r) == s.1 / (c * r)));
        for layer in 0..3 {
            let rw = spec.tube.waist_radius + layer as Real * spec.layer_spacing;
            // Every layer is cut as wide: fullness × the inner waist.
            let width = spec.fullness * std::f32::consts::TAU * spec.tube.waist_radius;
            // Around: a chord of the fabric's own circumference.
            let chord = 2.0
                * spec.fullness
                * spec.tube.waist_radius
                * (std::f32::consts::PI / c as Real).sin();
            let down = spec.tube.length / (r - 1) as Real;
            for &(i, j, l0, kind) in &springs {
                if i / (c * r) != layer || kind != SpringKind::Stretch {
                    continue;
                }
                let expect = if i % r == j % r { chord } else { down };
                assert!((l0 - expect).abs() < 1e-5, "{i}-{j}: {l0} vs {expect}");
            }
            // The waist ring is gathered: `fullness · inner waist / this waist` times shorter
            // than the fabric.
            let ring: Real = (0..c)
                .map(|a| {
                    dist(
                        cloth.rest[layer * c * r + a * r],
                        cloth.rest[layer * c * r + ((a + 1) % c) * r],
                    )
                })
                .sum();
            let gather = spec.fullness * spec.tube.waist_radius / rw;
            assert!((ring * gather - c as Real * chord).abs() < 1e-3 * width);
            // Area of the fabric, not of the gathered placement.
            let area: Real = cloth.area[layer * c * r..(layer + 1) * c * r].iter().sum();
            assert!((area - c as Real * chord * spec.tube.length).abs() < 1e-3 * area);
        }
        // In place the gathered fabric is compressed: Hooke springs would push hard, the
        // pāʻū's buckle and push only as its bend springs do (bend sheet value 1 N/m here; what
        // is left is mostly the fold seed's slight stretch of the top warp springs, in tension).
        assert!(cloth.springs.buckles);
        let pushes = max_spring_force(&cloth, &cloth.rest);
        let mut hooke = cloth.clone();
        hooke.springs.buckles = false;
        let hooke = max_spring_force(&hooke, &hooke.rest);
        assert!(
            hooke > 1.0 && pushes > 1e-3 && pushes < 0.05 * hooke,
            "{pushes} {hooke}"
        );
        assert_eq!(cloth.layer_gap, Some(spec.layer_spacing));
    }

    #[test]
    fn ti_leaves_are_separate_flat_sheets() {
        let spec = TiLeafSpec {
            strips: 10,
            rows: 8,
            ..Default::default()
        };
        let cloth = Cloth::build(&GarmentSpec::TiLeaf(spec.clone())).unwrap();
        let (j, r, s) = (LEAF_COLUMNS, spec.rows, spec.strips);
        assert_eq!(cloth.len(), s * j * r);
        // Each leaf has the springs of a lone j × r sheet and none reaches another leaf.
        assert_eq!(
            cloth.springs.count_kind(SpringKind::Stretch),
            s * ((j - 1) * r + j * (r - 1))
        );
        assert_eq!(
            cloth.springs.count_kind(SpringKind::Shear),
            s * 2 * (j - 1) * (r - 1)
        );
        assert_eq!(
            cloth.springs.count_kind(SpringKind::Bend),
            s * ((j - 2) * r + j * (r - 2))
        );
        assert!(all_springs(&cloth)
            .iter()
            .all(|p| p.0 / (j * r) == p.1 / (j * r)));
        // A flat leaf is placed as cut: at rest where it starts.
        assert!(max_spring_force(&cloth, &cloth.rest) < 1e-3);
        let across = spec.strip_width / (j - 1) as Real;
        for &(a, b, l0, kind) in &all_springs(&cloth) {
            if kind == SpringKind::Stretch && a % r == b % r {
                assert!((l0 - across).abs() < 1e-5);
            }
        }
        let area = cloth.total_area();
        let expect = s as Real * spec.strip_width * spec.tube.length;
        assert!((area - expect).abs() < 1e-3 * expect, "{area} vs {expect}");
        assert_eq!(cloth.pinned.iter().filter(|p| **p).count(), s * j);
        assert_eq!(cloth.triangles.len(), s * 2 * (j - 1) * (r - 1));
        assert_eq!(cloth.layer_gap, None);
    }

    #[test]
    fn texture_coordinates_span_each_piece() {
        for spec in [
            GarmentSpec::Pau(PauSpec {
                columns: 8,
                rows: 3,
                ..Default::default()
            }),
            GarmentSpec::TiLeaf(TiLeafSpec {
                strips: 4,
                rows: 3,
                ..Default::default()
            }),
            GarmentSpec::Skirt(SkirtSpec::default()),
        ] {
            let cloth = Cloth::build(&spec).unwrap();
            for piece in cloth.uv.chunks(cloth.piece_len) {
                let (u, v): (Vec<_>, Vec<_>) = piece.iter().map(|t| (t[0], t[1])).unzip();
                let lo = |a: &[Real]| a.iter().copied().fold(Real::MAX, Real::min);
                let hi = |a: &[Real]| a.iter().copied().fold(Real::MIN, Real::max);
                assert_eq!((lo(&u), lo(&v), hi(&v)), (0.0, 0.0, 1.0), "{spec:?}");
                assert!(hi(&u) <= 1.0 && hi(&u) > 0.5);
            }
            // v = 0 exactly on the pinned waist or band.
            for (p, t) in cloth.uv.iter().enumerate() {
                assert_eq!(cloth.pinned[p], t[1] == 0.0);
            }
        }
    }

    #[test]
    fn impossible_costumes_are_refused_with_the_reason() {
        let e = Cloth::build(&GarmentSpec::Pau(PauSpec {
            fullness: 0.8,
            ..Default::default()
        }))
        .unwrap_err();
        assert!(e.to_string().contains("fullness") && e.to_string().contains("below 1"));
        let e = Cloth::build(&GarmentSpec::Pau(PauSpec {
            layers: 4,
            ..Default::default()
        }))
        .unwrap_err();
        assert!(e.to_string().contains("layers"), "{e}");
        let e = Cloth::build(&GarmentSpec::Pau(PauSpec {
            layer_spacing: 0.0,
            ..Default::default()
        }))
        .unwrap_err();
        assert!(e.to_string().contains("layer_spacing"), "{e}");
        // Three layers 3.5 cm apart need a fabric longer than the outer waist (0.22 m radius).
        let e = Cloth::build(&GarmentSpec::Pau(PauSpec {
            fullness: 1.4,
            layers: 3,
            ..Default::default()
        }))
        .unwrap_err();
        assert!(e.to_string().contains("outer layer's waist"), "{e}");
        // 2π·0.15 m = 0.94 m of band holds 26 leaves of 3.5 cm, not 30.
        let e = Cloth::build(&GarmentSpec::TiLeaf(TiLeafSpec {
            strips: 30,
            ..Default::default()
        }))
        .unwrap_err();
        assert!(e.to_string().contains("at most 26 fit"), "{e}");
        assert!(Cloth::build(&GarmentSpec::TiLeaf(TiLeafSpec {
            strips: 26,
            ..Default::default()
        }))
        .is_ok());
    }
}
