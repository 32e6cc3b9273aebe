//! PARTS.csv: one morph per row (`name,model,scan` and optional columns), read into [`Part`]s
//! with every error naming its line; and the `twinmorph morph` command line of a part.

use serde::{Deserialize, Serialize};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

const REQUIRED: [&str; 3] = ["name", "model", "scan"];
const OPTIONAL: [&str; 6] = ["params", "measured", "solver", "align", "abaqus_mp_mode", "abaqus_memory"];

/// One row of PARTS.csv, paths resolved against the CSV's directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Part {
    /// Line of the row in PARTS.csv (1-based).
    pub line: usize,
    pub name: String,
    pub model: PathBuf,
    pub scan: PathBuf,
    pub params: Option<PathBuf>,
    /// Measured element sets, blank-separated in the cell.
    pub measured: Vec<String>,
    pub solver: Option<String>,
    pub align: Option<String>,
    pub abaqus_mp_mode: Option<String>,
    pub abaqus_memory: Option<String>,
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("{file}:{line}: {message}")]
pub struct PartsError {
    pub file: PathBuf,
    pub line: usize,
    pub message: String,
}

/// Cells of one CSV line: comma-separated, `"…"` quoting with `""` for a quote.
fn cells(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cell = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                cell.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (false, '"') if cell.trim().is_empty() => {
                cell.clear();
                quoted = true;
            }
            (false, ',') => out.push(std::mem::take(&mut cell).trim().to_string()),
            (_, c) => cell.push(c),
        }
    }
    if quoted {
        return Err("a quoted cell is not closed".into());
    }
    out.push(cell.trim().to_string());
    Ok(out)
}

/// What the batch itself keeps in OUT: no part may be named like one of these.
pub const BATCH_ENTRIES: [&str; 9] =
    ["logs", "status", "parts.json", "summary.csv", "summary.json", "summary.html", "series.vtu", "twinmorph.sbatch", "slurm_job_id"];

/// A part name becomes a directory name: letters, digits, `_ - .`, not starting with `.` or `-`,
/// and none of the batch's own entries.
fn check_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty() && !name.starts_with(['.', '-']) && name.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
    if !ok {
        return Err(format!("part name {name:?} must be letters, digits, _ - . (it names the part's output directory)"));
    }
    match BATCH_ENTRIES.iter().find(|e| e.eq_ignore_ascii_case(name)) {
        Some(e) => Err(format!("part name {name:?} is taken by the batch's own {e} in the output directory")),
        None => Ok(()),
    }
}

/// Read PARTS.csv text; `file` names it in errors and its directory resolves relative paths.
pub fn parse_parts(text: &str, file: &Path) -> Result<Vec<Part>, PartsError> {
    let err = |line: usize, message: String| PartsError { file: file.to_path_buf(), line, message };
    let base = file.parent().unwrap_or(Path::new(""));
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (head_line, head) = rows.next().ok_or_else(|| err(1, "no header line (name,model,scan,…)".into()))?;
    let header: Vec<String> = cells(head).map_err(|m| err(head_line, m))?.into_iter().map(|h| h.to_ascii_lowercase()).collect();
    if let Some(unknown) = header.iter().find(|h| !REQUIRED.contains(&h.as_str()) && !OPTIONAL.contains(&h.as_str())) {
        return Err(err(head_line, format!("unknown column {unknown:?} (columns: {}, {})", REQUIRED.join(", "), OPTIONAL.join(", "))));
    }
    let missing: Vec<&str> = REQUIRED.iter().copied().filter(|r| !header.iter().any(|h| h == r)).collect();
    if !missing.is_empty() {
        return Err(err(head_line, format!("missing column(s) {}", missing.join(", "))));
    }
    let mut parts: Vec<Part> = Vec::new();
    for (line, text) in rows {
        let values = cells(text).map_err(|m| err(line, m))?;
        if values.len() != header.len() {
            return Err(err(line, format!("{} cells, the header has {}", values.len(), header.len())));
        }
        let get = |col: &str| header.iter().position(|h| h == col).map(|i| values[i].clone()).filter(|v| !v.is_empty());
        let path = |col: &str| get(col).map(|v| base.join(v));
        let name = get("name").unwrap_or_default();
        check_name(&name).map_err(|m| err(line, m))?;
        // Case-blind: on a case-insensitive file system P1 and p1 would share a directory.
        if let Some(first) = parts.iter().find(|p| p.name.eq_ignore_ascii_case(&name)) {
            return Err(err(line, format!("part name {name} is also on line {}", first.line)));
        }
        let (Some(model), Some(scan)) = (path("model"), path("scan")) else {
            return Err(err(line, "model and scan must not be empty".into()));
        };
        let measured = get("measured").map(|m| m.split_whitespace().map(String::from).collect()).unwrap_or_default();
        let part = Part {
            line,
            name,
            model,
            scan,
            params: path("params"),
            measured,
            solver: get("solver"),
            align: get("align"),
            abaqus_mp_mode: get("abaqus_mp_mode"),
            abaqus_memory: get("abaqus_memory"),
        };
        parts.push(part);
    }
    if parts.is_empty() {
        return Err(err(head_line, "no parts below the header".into()));
    }
    Ok(parts)
}

/// Settings of the whole batch that a row may override.
#[derive(Debug, Clone, Default)]
pub struct BatchDefaults {
    pub solver: Option<String>,
    pub abaqus_mp_mode: Option<String>,
    pub abaqus_memory: Option<String>,
}

/// `twinmorph morph …` arguments of a part (without the program), into `out/NAME`, always
/// with `--resume`: a rerun or a requeued task continues the part's checkpoint.
pub fn morph_args(part: &Part, out: &Path, threads: usize, defaults: &BatchDefaults) -> Vec<OsString> {
    let mut a: Vec<OsString> =
        vec!["morph".into(), part.model.clone().into(), part.scan.clone().into(), "-o".into(), out.join(&part.name).into()];
    a.extend(["--threads".into(), threads.to_string().into(), "--resume".into()]);
    if let Some(p) = &part.params {
        a.extend(["--params".into(), p.clone().into()]);
    }
    if !part.measured.is_empty() {
        a.push("--measured".into());
        a.extend(part.measured.iter().map(OsString::from));
    }
    let flags = [
        ("--solver", part.solver.as_ref().or(defaults.solver.as_ref())),
        ("--align", part.align.as_ref()),
        ("--abaqus-mp-mode", part.abaqus_mp_mode.as_ref().or(defaults.abaqus_mp_mode.as_ref())),
        ("--abaqus-memory", part.abaqus_memory.as_ref().or(defaults.abaqus_memory.as_ref())),
    ];
    for (flag, value) in flags {
        if let Some(v) = value {
            a.extend([flag.into(), v.into()]);
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<Part>, PartsError> {
        parse_parts(text, Path::new("/data/parts.csv"))
    }

    #[test]
    fn rows_are_read_with_quotes_optional_columns_and_relative_paths() {
        let parts =
            parse("name,model,scan,measured,solver\n# a comment\np1,m.inp,s1.stl,SKIN RAILS,calculix\n\"p,2\"x,/abs/m.inp,\"s 2.stl\",,\n")
                .unwrap_err();
        assert_eq!(parts.line, 4, "{parts}");
        let parts =
            parse("name,model,scan,measured,solver\r\np1,m.inp,s1.stl,SKIN RAILS,calculix\r\np2,/abs/m.inp,\"s \"\"2\"\".stl\",,\r\n")
                .unwrap();
        assert_eq!(parts.len(), 2);
        assert_eq!(
            (parts[0].model.as_path(), parts[0].measured.clone(), parts[0].solver.as_deref()),
            (Path::new("/data/m.inp"), vec!["SKIN".to_string(), "RAILS".into()], Some("calculix"))
        );
        assert_eq!(
            (parts[1].model.as_path(), parts[1].scan.as_path(), parts[1].solver.as_deref()),
            (Path::new("/abs/m.inp"), Path::new("/data/s \"2\".stl"), None)
        );
        let args = morph_args(&parts[0], Path::new("/out"), 2, &BatchDefaults { solver: Some("builtin".into()), ..Default::default() });
        let args: Vec<String> = args.iter().map(|a| a.to_string_lossy().into_owned()).collect();
        assert_eq!(
            args.join(" "),
            "morph /data/m.inp /data/s1.stl -o /out/p1 --threads 2 --resume --measured SKIN RAILS --solver calculix"
        );
    }

    #[test]
    fn bad_tables_name_the_line() {
        let e = |t: &str| parse(t).unwrap_err().to_string();
        assert_eq!(e("name,model\np1,m.inp\n"), "/data/parts.csv:1: missing column(s) scan");
        assert!(e("name,model,scan,colour\n").contains(":1: unknown column \"colour\""));
        assert_eq!(e("name,model,scan\np1,m,s\np1,m,t\n"), "/data/parts.csv:3: part name p1 is also on line 2");
        assert!(e("name,model,scan\np1,m\n").contains(":2: 2 cells, the header has 3"));
        assert!(e("name,model,scan\n../x,m,s\n").contains(":2: part name \"../x\""));
        assert!(e("name,model,scan\n").contains("no parts"));
        assert!(e("name,model,scan\nlogs,m,s\n").contains(":2: part name \"logs\" is taken by the batch's own logs"));
        assert!(e("name,model,scan\nSummary.csv,m,s\n").contains("taken by the batch's own summary.csv"));
        assert_eq!(e("name,model,scan\np1,m,s\nP1,m,t\n"), "/data/parts.csv:3: part name P1 is also on line 2");
        assert!(e("name,model,scan\np1,,s\n").contains(":2: model and scan must not be empty"));
    }
}
