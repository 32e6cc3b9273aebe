//! Which solver a run uses: `auto` takes the first solver in the preference order that is
//! usable here and can model the deck; a solver named by the user is never replaced.

use twinmorph_deck::Dialect;
use twinmorph_morph::report::SolverStatus;

/// One of the three solvers behind the `Solver` trait.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolverKind {
    Abaqus,
    Calculix,
    Builtin,
}

/// The design order: Abaqus when licensed, otherwise CalculiX, otherwise the built-in solver.
pub const DEFAULT_ORDER: [SolverKind; 3] = [SolverKind::Abaqus, SolverKind::Calculix, SolverKind::Builtin];

/// `--solver`: a solver by name, or `auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum SolverArg {
    /// The first usable solver of the preference order that can model the deck.
    #[default]
    Auto,
    /// The built-in Rust shell solver (no licence).
    Builtin,
    /// CalculiX `ccx` (`$TWINMORPH_CCX`, `$TWINMORPH_WRAPPER_DIR/calculix/run` or PATH).
    Calculix,
    /// Abaqus (`$TWINMORPH_ABAQUS`, `$TWINMORPH_WRAPPER_DIR/abaqus/run` or PATH).
    Abaqus,
}

impl SolverArg {
    /// The solver named, `None` for `auto`.
    pub fn named(self) -> Option<SolverKind> {
        match self {
            SolverArg::Auto => None,
            SolverArg::Builtin => Some(SolverKind::Builtin),
            SolverArg::Calculix => Some(SolverKind::Calculix),
            SolverArg::Abaqus => Some(SolverKind::Abaqus),
        }
    }
}

impl SolverKind {
    pub fn id(self) -> &'static str {
        match self {
            SolverKind::Abaqus => "abaqus",
            SolverKind::Calculix => "calculix",
            SolverKind::Builtin => "builtin",
        }
    }

    pub fn from_id(word: &str) -> Option<SolverKind> {
        DEFAULT_ORDER.into_iter().find(|k| k.id().eq_ignore_ascii_case(word.trim()))
    }

    /// The dialect the solver reads decks in; `None` for the built-in solver (it follows the deck).
    pub fn dialect(self) -> Option<Dialect> {
        match self {
            SolverKind::Abaqus => Some(Dialect::Abaqus),
            SolverKind::Calculix => Some(Dialect::Calculix),
            SolverKind::Builtin => None,
        }
    }
}

/// A preference order such as `calculix,abaqus,builtin`: known names, each at most once.
pub fn parse_order(text: &str) -> Result<Vec<SolverKind>, String> {
    let mut order = Vec::new();
    for word in text.split(',').map(str::trim).filter(|w| !w.is_empty()) {
        let kind = SolverKind::from_id(word).ok_or_else(|| format!("unknown solver {word:?} (known: abaqus, calculix, builtin)"))?;
        if order.contains(&kind) {
            return Err(format!("{word} is named twice"));
        }
        order.push(kind);
    }
    if order.is_empty() {
        return Err("names no solver".into());
    }
    Ok(order)
}

/// The first usable candidate that `can_model` accepts. Candidates tried and refused get
/// their `skipped` reason; those after the chosen one are dropped (they were not needed).
pub fn first_capable(
    candidates: Vec<(SolverKind, SolverStatus)>,
    mut can_model: impl FnMut(SolverKind) -> Result<(), String>,
) -> (Option<SolverKind>, Vec<SolverStatus>) {
    let mut tried = Vec::new();
    for (kind, mut status) in candidates {
        if status.usable {
            match can_model(kind) {
                Ok(()) => {
                    tried.push(status);
                    return (Some(kind), tried);
                }
                Err(why) => status.skipped = Some(why),
            }
        }
        tried.push(status);
    }
    (None, tried)
}

/// The solver chosen with its reading of the deck, and every solver tried.
pub type ChosenRead<L> = (Option<(SolverKind, L)>, Vec<SolverStatus>);

/// [`first_capable`] where each solver judges the deck as read in its own dialect
/// ([`SolverKind::dialect`]): `load` reads it once per dialect in turn, and a deck that cannot
/// be read stops the choice with that error. Returns the solver chosen with its reading.
pub fn first_capable_read<L, E>(
    candidates: Vec<(SolverKind, SolverStatus)>,
    mut load: impl FnMut(Option<Dialect>) -> Result<L, E>,
    mut can_model: impl FnMut(SolverKind, &L) -> Result<(), String>,
) -> Result<ChosenRead<L>, E> {
    let mut loaded: Option<(Option<Dialect>, L)> = None;
    let mut failure = None;
    let (chosen, tried) = first_capable(candidates, |kind| {
        if failure.is_some() {
            return Err("the deck could not be read".into());
        }
        if loaded.as_ref().map(|l| l.0) != Some(kind.dialect()) {
            match load(kind.dialect()) {
                Ok(l) => loaded = Some((kind.dialect(), l)),
                Err(e) => {
                    failure = Some(e);
                    return Err("the deck could not be read".into());
                }
            }
        }
        let (_, l) = loaded.as_ref().ok_or("the deck could not be read")?;
        can_model(kind, l)
    });
    if let Some(e) = failure {
        return Err(e);
    }
    Ok((chosen.zip(loaded.map(|l| l.1)), tried))
}

/// One line on what was chosen and why the solvers before it were not.
pub fn describe(chosen: SolverKind, asked: SolverArg, tried: &[SolverStatus]) -> String {
    let facts = |s: &SolverStatus| {
        let mut f: Vec<String> = s.version.iter().cloned().collect();
        f.extend(s.program.iter().map(|p| format!("at {p}")));
        f.extend(s.detail.iter().cloned());
        f.join(", ")
    };
    let Some(named) = asked.named() else {
        let mut parts = Vec::new();
        for s in tried {
            parts.push(match (&s.reason, &s.skipped) {
                (Some(why), _) => format!("{} not usable: {why}", s.solver),
                (None, Some(why)) => format!("{} skipped: {why}", s.solver),
                (None, None) => format!("{}: {}", s.solver, facts(s)),
            });
        }
        return format!("solver: {} (auto; {})", chosen.id(), parts.join("; "));
    };
    let status = tried.iter().find(|s| s.solver == named.id());
    let note = status.map(|s| match &s.reason {
        Some(why) => format!("; warning: {why}"),
        None => format!("; {}", facts(s)),
    });
    format!("solver: {} (--solver {}{})", chosen.id(), named.id(), note.unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(kind: SolverKind, usable: bool) -> (SolverKind, SolverStatus) {
        let reason = (!usable).then(|| "no launcher".to_string());
        (kind, SolverStatus { solver: kind.id().into(), usable, version: None, program: None, detail: None, reason, skipped: None })
    }

    #[test]
    fn orders_are_parsed_and_checked() {
        assert_eq!(parse_order("calculix, abaqus,builtin").unwrap(), vec![SolverKind::Calculix, SolverKind::Abaqus, SolverKind::Builtin]);
        assert_eq!(parse_order("builtin").unwrap(), vec![SolverKind::Builtin]);
        assert!(parse_order("ccx").unwrap_err().contains("unknown solver \"ccx\""));
        assert!(parse_order("builtin,builtin").unwrap_err().contains("twice"));
        assert!(parse_order(" , ").is_err());
    }

    #[test]
    fn the_first_usable_capable_solver_is_chosen() {
        let candidates = vec![status(SolverKind::Abaqus, false), status(SolverKind::Calculix, true), status(SolverKind::Builtin, true)];
        let (chosen, tried) = first_capable(candidates.clone(), |_| Ok(()));
        assert_eq!(chosen, Some(SolverKind::Calculix));
        assert_eq!(tried.len(), 2);
        let line = describe(SolverKind::Calculix, SolverArg::Auto, &tried);
        assert!(line.starts_with("solver: calculix (auto; abaqus not usable: no launcher; calculix"), "{line}");

        let (chosen, tried) = first_capable(candidates, |k| if k == SolverKind::Calculix { Err("S8R".into()) } else { Ok(()) });
        assert_eq!(chosen, Some(SolverKind::Builtin));
        assert_eq!(tried[1].skipped.as_deref(), Some("S8R"));
        assert!(describe(SolverKind::Builtin, SolverArg::Auto, &tried).contains("calculix skipped: S8R"));
    }

    #[test]
    fn nothing_is_chosen_when_no_solver_can_model_the_deck() {
        let (chosen, tried) = first_capable(vec![status(SolverKind::Builtin, true)], |_| Err("S8R elements".into()));
        assert_eq!(chosen, None);
        assert_eq!(tried[0].skipped.as_deref(), Some("S8R elements"));
    }
}
