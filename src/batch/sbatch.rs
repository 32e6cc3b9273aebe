//! The SLURM array script of a batch: one task per part, each a `twinmorph morph … --resume`
//! that checkpoints on SIGTERM and requeues itself, since SLURM does not requeue a timeout.

use std::ffi::OsString;
use std::path::Path;

/// `--slurm` options; `template` holds the user's own lines (`#SBATCH …`, `module load …`).
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    pub time: Option<String>,
    pub cpus_per_task: usize,
    pub mem: Option<String>,
    pub template: Option<String>,
}

/// A word for bash, single-quoted unless it is plainly safe.
pub fn shell_word(word: &str) -> String {
    if !word.is_empty() && word.chars().all(|c| c.is_ascii_alphanumeric() || "_-./=:@%+,".contains(c)) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

fn command_line(program: &Path, args: &[OsString]) -> String {
    std::iter::once(program.as_os_str())
        .chain(args.iter().map(OsString::as_os_str))
        .map(|w| shell_word(&w.to_string_lossy()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The script text. `tasks[i]` is part i's name and morph arguments; `out` is absolute.
pub fn sbatch_script(program: &Path, tasks: &[(String, Vec<OsString>)], out: &Path, o: &SlurmOptions) -> String {
    let out_w = shell_word(&out.to_string_lossy());
    let mut s = String::from("#!/bin/bash\n# Written by twinmorph batch --slurm: one array task per part of the batch.\n");
    s.push_str(&format!(
        "#SBATCH --job-name=twinmorph\n#SBATCH --array=0-{}\n#SBATCH --cpus-per-task={}\n",
        tasks.len().saturating_sub(1),
        o.cpus_per_task
    ));
    s.push_str(&format!("#SBATCH --output={}/logs/slurm-%A_%a.out\n", out.to_string_lossy()));
    // TERM to the batch shell 120 s before the time limit; the trap below checkpoints and requeues.
    s.push_str("#SBATCH --signal=B:TERM@120\n#SBATCH --requeue\n#SBATCH --open-mode=append\n");
    for (flag, value) in [("partition", &o.partition), ("time", &o.time), ("mem", &o.mem)] {
        if let Some(v) = value {
            s.push_str(&format!("#SBATCH --{flag}={v}\n"));
        }
    }
    let template = o.template.as_deref().unwrap_or_default();
    let (directives, setup): (Vec<&str>, Vec<&str>) =
        template.lines().filter(|l| !l.starts_with("#!")).partition(|l| l.trim_start().starts_with("#SBATCH"));
    for l in directives {
        s.push_str(l.trim());
        s.push('\n');
    }
    s.push_str("set -u\n");
    for l in setup {
        s.push_str(l);
        s.push('\n');
    }
    s.push_str("case \"$SLURM_ARRAY_TASK_ID\" in\n");
    for (i, (name, args)) in tasks.iter().enumerate() {
        s.push_str(&format!("  {i}) name={} ; cmd=({}) ;;\n", shell_word(name), command_line(program, args)));
    }
    s.push_str("  *) echo \"twinmorph: no part for array task $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;\nesac\n");
    s.push_str(&format!("out={out_w}\nmkdir -p \"$out/logs\" \"$out/status\"\nrm -f \"$out/status/$name.exit\"\n"));
    s.push_str(
        "\"${cmd[@]}\" >>\"$out/logs/$name.log\" 2>&1 &\npid=$!\nterm=0\n\
         # On TERM (the time limit near, or scancel --batch --signal=TERM): let twinmorph checkpoint, then requeue.\n\
         trap 'term=1; kill -TERM \"$pid\" 2>/dev/null' TERM\n\
         wait \"$pid\"; rc=$?\n\
         # The trap cuts the first wait short (143); the second gets twinmorph's own status.\n\
         if [ \"$term\" = 1 ]; then wait \"$pid\"; rc=$?; fi\n\
         if [ \"$term\" = 1 ] && [ \"$rc\" = 130 ]; then\n  scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"\n  exit 0\nfi\n\
         echo \"$rc\" >\"$out/status/$name.exit\"\nexit \"$rc\"\n",
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_quoted_for_bash() {
        assert_eq!(shell_word("/data/a-b_1.inp"), "/data/a-b_1.inp");
        assert_eq!(shell_word("it's here"), r"'it'\''s here'");
        assert_eq!(shell_word(""), "''");
        assert_eq!(shell_word("$HOME"), "'$HOME'");
    }

    #[test]
    fn the_script_has_one_task_per_part_and_the_requeue_trap() {
        let tasks = vec![
            ("p1".to_string(), vec![OsString::from("morph"), OsString::from("a b.inp")]),
            ("p2".to_string(), vec![OsString::from("morph")]),
        ];
        let o = SlurmOptions {
            partition: Some("cae".into()),
            cpus_per_task: 4,
            template: Some("#!/bin/bash\n#SBATCH --account=sheet\nmodule load abaqus\n".into()),
            ..Default::default()
        };
        let s = sbatch_script(Path::new("/opt/twinmorph"), &tasks, Path::new("/runs/out"), &o);
        for needle in [
            "#SBATCH --array=0-1\n",
            "#SBATCH --cpus-per-task=4\n",
            "#SBATCH --partition=cae\n",
            "#SBATCH --account=sheet\n",
            "#SBATCH --signal=B:TERM@120\n",
            "#SBATCH --requeue\n",
            "module load abaqus\n",
            "  0) name=p1 ; cmd=(/opt/twinmorph morph 'a b.inp') ;;\n",
            "scontrol requeue",
        ] {
            assert!(s.contains(needle), "{needle:?} missing:\n{s}");
        }
        assert!(
            s.find("#SBATCH --account").unwrap() < s.find("set -u").unwrap(),
            "directives after the first command are ignored by sbatch"
        );
    }
}
