//! Reproduces the paper's Table II (lateral pushes while walking, Sec. VI-B) and Table III (a
//! 150 ms motor block while walking, Sec. VI-C) with the real processes: every trial is one run
//! of a controller's walking stack through `launch`, with a scenario written for the trial.
//!
//! Modules, one idea each: [`cli`] (the command line), [`interrupt`] (stopping a sweep), [`push_times`] (the paper's push times
//! from the gait reference), [`scenario`] (the per-trial scenario file), [`trial`] (a trial's
//! identity and one run through `launch`), [`trace`] (the base trace from the recording),
//! [`store`] (`trials.jsonl`: resume, shards, merge), [`sweep`] (the trial list and running it),
//! [`tables`] (classification and the tables beside the paper's), [`plots`] (SVG figures),
//! [`provenance`] (command, commit, date, machine), [`report`] (RESULTS.md).

pub mod cli;
pub mod interrupt;
pub mod plots;
pub mod provenance;
pub mod push_times;
pub mod report;
pub mod scenario;
pub mod store;
pub mod sweep;
pub mod tables;
pub mod trace;
pub mod trial;
