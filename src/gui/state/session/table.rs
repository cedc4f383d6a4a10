//! The rate table's work on the session: the turn the unit makes now, the simulated table's next step and its own run, and stopping it.

use super::*;
use crate::calib::core::axis::SignedAxis;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::sim::Command;

impl Session {
    /// The unit's mean rate over the last half second, °/s.
    pub fn recent_rate_dps(&self) -> Option<f64> {
        let n = ((0.5 * self.rate_hz()) as usize).clamp(1, self.samples.len().max(1));
        let tail = self.samples.get(self.samples.len().checked_sub(n)?..)?;
        if tail.is_empty() {
            return None;
        }
        let mean = tail.iter().map(|s| s.gyro).sum::<nalgebra::Vector3<f64>>() / n as f64;
        Some(mean.norm().to_degrees())
    }

    /// The turn over the last half second about the axis that is up, with its sign (a
    /// rate step's own sign convention): that axis and °/s.
    pub fn recent_turn(&self) -> Option<(SignedAxis, f64)> {
        let n = ((0.5 * self.rate_hz()) as usize).clamp(10, self.samples.len().max(10));
        let tail = self.samples.get(self.samples.len().checked_sub(n)?..)?;
        let k = tail.len() as f64;
        let accel = tail.iter().map(|s| s.accel).sum::<nalgebra::Vector3<f64>>() / k;
        let gyro = tail.iter().map(|s| s.gyro).sum::<nalgebra::Vector3<f64>>() / k;
        let (up, _) = SignedAxis::nearest(&accel)?;
        Some((up, gyro.dot(&up.unit()).to_degrees()))
    }

    /// Whether the table still turns: faster than 40 % of the slowest planned rate.
    pub fn table_turning(&self) -> bool {
        let slowest = self
            .plan
            .gyroscope
            .as_ref()
            .and_then(|g| g.rates_dps.iter().map(|r| r.abs()).reduce(f64::min))
            .unwrap_or(12.5);
        self.recent_rate_dps().is_some_and(|r| r > 0.4 * slowest)
    }

    pub(super) fn slowest_rate(&self) -> f64 {
        self.plan
            .gyroscope
            .as_ref()
            .and_then(|g| g.rates_dps.iter().map(|r| r.abs()).reduce(f64::min))
            .unwrap_or(12.5)
    }

    /// Set the simulated table for the first rate step still missing.
    pub fn table_step(&mut self) {
        let Some(kind) = self.next_rate_step() else {
            return;
        };
        self.send_table(kind, false);
    }

    /// The first planned rate step not captured yet.
    pub fn next_rate_step(&self) -> Option<SegmentKind> {
        self.tracker.missing().into_iter().find(|k| !k.is_pose())
    }

    pub(super) fn send_table(&mut self, kind: SegmentKind, remount: bool) {
        let SegmentKind::Rate { mounting, rate_dps } = kind else {
            return;
        };
        let commands = self.table_commands(mounting, rate_dps, remount);
        for c in &commands {
            self.command(*c);
        }
        self.table_sent = Some(kind);
        let words: Vec<String> = commands.iter().map(Command::to_string).collect();
        self.say(format!("simulated table: {}", words.join(", then ")));
    }

    /// What the simulated table needs for a step: remount the unit when it is not already up on
    /// that axis (or always, with `remount`), then set the rate.
    pub fn table_commands(
        &self,
        mounting: SignedAxis,
        rate_dps: f64,
        remount: bool,
    ) -> Vec<Command> {
        let up = self
            .samples
            .last()
            .and_then(|s| SignedAxis::nearest(&s.accel))
            .map(|(a, _)| a);
        let mut commands = Vec::new();
        if remount || up != Some(mounting) {
            commands.push(Command::Mount(mounting));
        }
        commands.push(Command::Rate(rate_dps));
        commands
    }

    /// Stop the table (the simulated one turns no more; a real one the technician stops).
    pub fn stop_table(&mut self) {
        self.table_auto = false;
        self.table_sent = None;
        if self.is_sim() {
            self.command(Command::Rate(0.0));
            self.say("simulated table: stopped".into());
        }
    }

    /// The simulated table running the remaining steps: the next one once the last is in.
    pub(super) fn run_table(&mut self) {
        if !self.table_auto || !self.is_sim() {
            return;
        }
        match self.next_rate_step() {
            Some(kind) if self.table_sent != Some(kind) => {
                let first = self.table_sent.is_none();
                self.send_table(kind, first);
            }
            Some(_) => {}
            None => self.stop_table(),
        }
    }
}
