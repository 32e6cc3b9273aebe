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
}

impl From<CaseArg> for CaseKind {
    fn from(c: CaseArg) -> CaseKind {
        match c {
            CaseArg::BeadPanel => CaseKind::BeadPanel,
            CaseArg::HatRail => CaseKind::HatRail,
            CaseArg::BentBracket => CaseKind::BentBracket,
            CaseArg::Assembly => CaseKind::Assembly,
        }
    }
}

#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// Which part.
    #[arg(value_enum)]
    pub case: CaseArg,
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
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Largest generated case (elements + scan triangles): a few GB of memory.
const MAX_CELLS: f64 = 3e7;

pub fn run(args: GenerateArgs) -> Result<Outcome, CliError> {
    if !(args.element_size > 0.05 && args.element_size < 100.0) {
        return Err(CliError::Usage(anyhow::anyhow!("--element-size must be above 0.05 and below 100 mm, got {}", args.element_size)));
    }
    for (name, v, max) in [("--noise", args.noise, 100.0), ("--crop", args.crop, 1e4)] {
        if !(0.0..=max).contains(&v) {
            return Err(CliError::Usage(anyhow::anyhow!("{name} must be a number from 0 to {max} mm, got {v}")));
        }
    }
    if args.shift_x.is_nan() || args.shift_x.abs() > 1e4 {
        return Err(CliError::Usage(anyhow::anyhow!("--shift-x must be a number of at most 10000 mm in size, got {}", args.shift_x)));
    }
    let cells = crate::cases::estimated_cells(args.case.into(), args.element_size);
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
        seed: args.seed,
    };
    let case = generate(args.case.into(), args.element_size, variant);
    if case.scan_tris.is_empty() {
        return Err(CliError::Usage(anyhow::anyhow!("--crop {} mm removes the whole scan", args.crop)));
    }
    std::fs::create_dir_all(&args.output).with_context(|| format!("cannot create {}", args.output.display())).map_err(CliError::Output)?;
    let write = |name: &str, bytes: &[u8]| {
        let p = args.output.join(name);
        crate::atomic::write_atomic(&p, bytes).with_context(|| format!("cannot write {}", p.display())).map_err(CliError::Output)
    };
    write("model.inp", case.deck.as_bytes())?;
    write("scan.stl", &case.scan_stl())?;
    let nodes: usize = case.parts.iter().map(|p| p.mesh.coords.len()).sum();
    let elems: usize = case.parts.iter().map(|p| p.mesh.faces.len()).sum();
    super::exit::print_stdout(&format!(
        "{:?}: {} nodes, {} shell elements, {} welds, scan {} triangles -> {}\n",
        args.case,
        nodes,
        elems,
        case.welds.len(),
        case.scan_tris.len(),
        args.output.display()
    ))?;
    Ok(Outcome::Ok)
}
