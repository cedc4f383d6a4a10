//! The hostile-but-realistic user's regression suite (issue: nothing lost, nothing silently
//! wrong): each case runs the binary as a technician or a script would and checks that no file
//! is lost, the message names the problem, and the exit code is the documented one.

#[path = "../common/bin.rs"]
#[allow(dead_code)]
mod bin;

mod device;
mod files;
mod inputs;
mod records;
mod trust;
mod unit;
