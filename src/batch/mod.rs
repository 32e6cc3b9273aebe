//! A series of morphs against one nominal model: the parts table, the SLURM array script and
//! the summary. Pure: the runs, files and scheduler calls are in `cli/batch.rs`.

pub mod parts;
pub mod sbatch;
pub mod summary;
