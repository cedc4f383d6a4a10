//! Most integration tests, in one binary so that a cold `cargo test` links one large executable
//! instead of six. Each module is the file of the same name. The pseudo-terminal tests stay in
//! binaries of their own (`serial`, `reconnect`): serialport's pty pair is not close-on-exec, so
//! a master fd would leak into the processes other tests here spawn.

#[path = "../common/bin.rs"]
#[allow(dead_code)]
mod bin;

mod broad;
mod cli;
mod coverage;
mod detect;
mod dynamic;
mod formats;
mod free;
mod fuzz;
mod handedness;
mod handheld;
mod logs;
mod logs_fuzz;
mod mag;
mod noise;
mod openaxes;
mod records;
mod recovery;
mod refusal;
mod thermal;
mod thermal_coverage;
