//! `twinmorph generate`: write a generated verification case (deck + scan) to a directory.

use super::{CliError, Outcome};
use crate::cases::{generate, CaseKind, ScanVariant};
use anyhow::Context;
use std::path::PathBuf;

/// The generated parts, as the command line names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CaseArg {
    BeadPanel,
    HatRail,
    BentBracket,
    Assembly,
    BumpPlate,
    SharpBracket,
}

impl From<CaseArg> for CaseKind {
    fn from(c: CaseArg) -> CaseKind {
        match c {
            CaseArg::BeadPanel => CaseKind::BeadPanel,
            CaseArg::HatRail => CaseKind::HatRail,
            CaseArg::BentBracket => CaseKind::BentBracket,
            CaseArg::Assembly => CaseKind::Assembly,
            CaseArg::BumpPlate => CaseKind::BumpPlate,
            CaseArg::SharpBracket => CaseKind::SharpBracket,
        }
    }
}

#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// Which part.
    #[arg(value_enum, required_unless_present = "from_deck")]
    pub case: Option<CaseArg>,
    /// Make the scan of this deck's shells instead of a generated part: moved by a known
    /// smooth field of --amplitude mm, split to half their size. Writes scan.stl and
    /// floor.json (the deck itself is the model). The damage options apply.
    #[arg(long, value_name = "DECK", conflicts_with = "case")]
    pub from_deck: Option<PathBuf>,
    /// Largest displacement scale of the --from-deck field, mm (default: 1 % of the shells' diagonal).
    #[arg(long, value_name = "MM", requires = "from_deck")]
    pub amplitude: Option<f64>,
    /// Output directory (model.inp, scan.stl).
    #[arg(short, long)]
    pub output: PathBuf,
    /// FE element size in mm (the scan is tessellated at half of it).
    #[arg(long, default_value_t = 5.0)]
    pub element_size: f64,
    /// Gaussian noise along the scan normals, σ in mm.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub noise: f64,
    /// Cut two unmeasured spots out of the scan.
    #[arg(long)]
    pub holes: bool,
    /// Crop this many mm of the scan's +x border.
    #[arg(long, default_value_t = 0.0)]
    pub crop: f64,
    /// Shift the scan by this many mm along x (large lateral shift).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub shift_x: f64,
    /// Press a dent smaller than the element size into the scan.
    #[arg(long)]
    pub dent: bool,
    /// Crop every border of the scan (outline and the part's own holes) by D mm.
    #[arg(long, value_name = "D", default_value_t = 0.0)]
    pub crop_all: f64,
    /// Cut N unmeasured round spots of --hole-radius out of the scan, at random inside the part.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub hole_count: usize,
    /// Radius of the --hole-count spots, mm.
    #[arg(long, value_name = "R", default_value_t = 25.0)]
    pub hole_radius: f64,
    /// Spike this share of the scan vertices (e.g. 0.005) along the normal.
    #[arg(long, value_name = "F", default_value_t = 0.0)]
    pub outliers: f64,
    /// Largest spike of --outliers, mm (spikes are 1/6 to 1 times it, either way).
    #[arg(long, value_name = "A", default_value_t = 3.0)]
    pub outlier_size: f64,
    /// Add N small debris patches floating 4 to 8 mm off the surface.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub debris: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Put the scan in a frame of its own: turn it by the rotation vector (axis × angle, in
    /// degrees) about the origin, then move it (mm). Writes scan_frame.json with the 4×4.
    #[arg(long, value_name = "RX,RY,RZ,TX,TY,TZ", value_delimiter = ',', allow_hyphen_values = true)]
    pub scan_frame: Vec<f64>,
}

/// The motion of `--scan-frame` (model frame → scan frame).
fn scan_frame(values: &[f64]) -> Result<Option<twinmorph_registration::RigidMotion>, CliError> {
    match values {
        [] => Ok(None),
        [rx, ry, rz, tx, ty, tz] if values.iter().all(|v| v.is_finite()) => Ok(Some(
            twinmorph_registration::RigidMotion::from_rotation_vector([rx.to_radians(), ry.to_radians(), rz.to_radians()], [*tx, *ty, *tz]),
        )),
        _ => Err(CliError::Usage(anyhow::anyhow!("--scan-frame takes six finite numbers RX,RY,RZ,TX,TY,TZ"))),
    }
}

/// The scan-to-model of the truth, the floor a morph can reach (issue 13).
fn scan_to_model_floor(case: &crate::cases::Case) -> serde_json::Value {
    serde_json::json!({
        "what": "scan-to-model of the model at its known deformed positions (the truth mesh): the floor a morph can reach",
        "scan_to_model": case.scan_to_model_floor(),
    })
}

/// Largest generated case (elements + scan triangles): a few GB of memory.
const MAX_CELLS: f64 = 3e7;

pub fn run(args: GenerateArgs) -> Result<Outcome, CliError> {
    if !(args.element_size > 0.05 && args.element_size < 100.0) {
        return Err(CliError::Usage(anyhow::anyhow!("--element-size must be above 0.05 and below 100 mm, got {}", args.element_size)));
    }
    let sizes = [
        ("--noise", args.noise, 100.0),
        ("--crop", args.crop, 1e4),
        ("--crop-all", args.crop_all, 1e4),
        ("--hole-radius", args.hole_radius, 1e4),
        ("--outlier-size", args.outlier_size, 1e3),
    ];
    for (name, v, max) in sizes {
        if !(0.0..=max).contains(&v) {
            return Err(CliError::Usage(anyhow::anyhow!("{name} must be a number from 0 to {max} mm, got {v}")));
        }
    }
    if !(0.0..=1.0).contains(&args.outliers) {
        return Err(CliError::Usage(anyhow::anyhow!("--outliers must be a share from 0 to 1, got {}", args.outliers)));
    }
    if args.hole_count > 1000 || args.debris > 100_000 {
        return Err(CliError::Usage(anyhow::anyhow!("--hole-count is at most 1000 and --debris at most 100000")));
    }
    if args.shift_x.is_nan() || args.shift_x.abs() > 1e4 {
        return Err(CliError::Usage(anyhow::anyhow!("--shift-x must be a number of at most 10000 mm in size, got {}", args.shift_x)));
    }
    let damage = crate::cases::Damage {
        crop_all: args.crop_all,
        hole_count: args.hole_count,
        hole_radius: args.hole_radius,
        outlier_fraction: args.outliers,
        outlier_size: args.outlier_size,
        debris: args.debris,
    };
    let Some(kind) = args.case else {
        return from_deck(&args, damage);
    };
    let cells = crate::cases::estimated_cells(kind.into(), args.element_size);
    if cells > MAX_CELLS {
        return Err(CliError::Usage(anyhow::anyhow!(
            "--element-size {} would make about {:.1e} elements and scan triangles (at most {MAX_CELLS:.0e}); give a larger size",
            args.element_size,
            cells
        )));
    }
    let variant = ScanVariant {
        noise_sigma: args.noise,
        holes: args.holes,
        crop: args.crop,
        shift_x: args.shift_x,
        dent: args.dent,
        damage,
        seed: args.seed,
    };
    let frame = scan_frame(&args.scan_frame)?;
    let mut case = generate(kind.into(), args.element_size, variant);
    if case.scan_tris.is_empty() {
        return Err(CliError::Usage(anyhow::anyhow!("the crop and holes asked for remove the whole scan")));
    }
    std::fs::create_dir_all(&args.output).with_context(|| format!("cannot create {}", args.output.display())).map_err(CliError::Output)?;
    let write = |name: &str, bytes: &[u8]| {
        let p = args.output.join(name);
        crate::atomic::write_atomic(&p, bytes).with_context(|| format!("cannot write {}", p.display())).map_err(CliError::Output)
    };
    write("model.inp", case.deck.as_bytes())?;
    let floor = serde_json::to_vec_pretty(&scan_to_model_floor(&case)).unwrap_or_default();
    write("floor.json", &floor)?;
    if let Some(m) = frame {
        case.scan_coords.iter_mut().for_each(|p| *p = m.apply(*p));
        let json = serde_json::json!({ "model_to_scan": m.matrix(), "matrix": m.inverse().matrix() });
        write("scan_frame.json", &serde_json::to_vec_pretty(&json).unwrap_or_default())?;
    }
    write("scan.stl", &case.scan_stl())?;
    let nodes: usize = case.parts.iter().map(|p| p.mesh.coords.len()).sum();
    let elems: usize = case.parts.iter().map(|p| p.mesh.faces.len()).sum();
    super::exit::print_stdout(&format!(
        "{:?}: {} nodes, {} shell elements, {} welds, scan {} triangles -> {}\n",
        kind,
        nodes,
        elems,
        case.welds.len(),
        case.scan_tris.len(),
        args.output.display()
    ))?;
    Ok(Outcome::Ok)
}

/// `generate --from-deck`: the scan and floor of a deck's own shells.
fn from_deck(args: &GenerateArgs, damage: crate::cases::Damage) -> Result<Outcome, CliError> {
    let deck = args.from_deck.as_deref().unwrap_or(std::path::Path::new(""));
    if args.amplitude.is_some_and(|a| !(a.is_finite() && a.abs() <= 1e4)) {
        return Err(CliError::Usage(anyhow::anyhow!("--amplitude must be a number of at most 10000 mm in size")));
    }
    let opts = twinmorph_deck::ParseOptions::default();
    let (_, model) = crate::fe_model::load_deck_and_model(deck, &opts).map_err(|e| CliError::Input(e.into()))?;
    let Some(mut scan) = crate::cases::from_deck::scan_of(&model, args.amplitude) else {
        return Err(CliError::Input(anyhow::anyhow!("{}: the model has no shell elements to make a scan of", deck.display())));
    };
    if !damage.is_none() {
        crate::cases::damage::apply(&scan.nominal, &mut scan.coords, &mut scan.tris, &damage, args.seed);
    }
    std::fs::create_dir_all(&args.output).with_context(|| format!("cannot create {}", args.output.display())).map_err(CliError::Output)?;
    let write = |name: &str, bytes: &[u8]| {
        let p = args.output.join(name);
        crate::atomic::write_atomic(&p, bytes).with_context(|| format!("cannot write {}", p.display())).map_err(CliError::Output)
    };
    let floor = serde_json::json!({
        "what": "scan-to-model of the deck's nodes moved by the known field (the truth mesh): the floor a morph can reach",
        "amplitude": scan.amplitude,
        "scan_to_model": scan.floor,
    });
    write("floor.json", &serde_json::to_vec_pretty(&floor).unwrap_or_default())?;
    write("scan.stl", &crate::cases::deck_out::stl_binary(&scan.coords, &scan.tris))?;
    super::exit::print_stdout(&format!(
        "{}: {} nodes, field {:.3} mm, scan {} triangles -> {}\n",
        deck.display(),
        model.coords.len(),
        scan.amplitude,
        scan.tris.len(),
        args.output.display()
    ))?;
    Ok(Outcome::Ok)
}
