//! The fit of a fixture's captures (and a chamber session's) on its own thread, on the whole
//! capture read there: from memory, or back from the capture's recording.

use super::*;

impl Session {
    /// Start the fit in the background on what is captured.
    pub fn start_fit(&mut self) {
        self.fit_count += 1;
        if self.mode() == Mode::Free {
            return self.start_free_fit();
        }
        if self.plan.thermal.is_some() {
            return self.start_thermal_fit();
        }
        let whole = self.samples.whole_later();
        let segments = self.tracker.captured.clone();
        let plan = self.plan.clone();
        let settings = FitSettings {
            noise: self.noise.as_ref().map(|n| n.record()),
            ..FitSettings::default()
        };
        let (tx, rx) = crossbeam_channel::bounded(1);
        let spawned = std::thread::Builder::new()
            .name("fit".into())
            .spawn(move || {
                let _ = tx.send(fit_on(whole, |samples| {
                    let rate = rate_from_time(samples).unwrap_or(200.0);
                    crate::calib::estimate::fit::fit(samples, rate, &segments, &plan, &settings)
                        .map(Box::new)
                        .map_err(|crate::calib::estimate::fit::FitError::Refused(why)| why)
                }));
            });
        self.fit_started = true;
        self.fit = match spawned {
            Ok(_) => FitState::Running(rx),
            Err(e) => FitState::Failed(format!("could not start the fit: {e}")),
        };
    }

    /// The fit of a chamber session: every plateau's captures, the thermal model beside the
    /// ordinary fit of the reference plateau.
    fn start_thermal_fit(&mut self) {
        let whole = self.samples.whole_later();
        let segments = self.thermal.all_segments(&self.tracker.captured);
        let plan = self.plan.clone();
        let (tx, rx) = crossbeam_channel::bounded(1);
        let (ttx, trx) = crossbeam_channel::bounded(1);
        let spawned = std::thread::Builder::new()
            .name("thermal fit".into())
            .spawn(move || {
                use crate::calib::thermal::{self, ThermalRefusal};
                let Some(tp) = plan.thermal.as_deref() else {
                    return;
                };
                let r = fit_on(whole, |samples| {
                    let rate = rate_from_time(samples).unwrap_or(200.0);
                    let r = thermal::calibrate(
                        samples,
                        rate,
                        &segments,
                        &plan,
                        tp,
                        &FitSettings::default(),
                    );
                    match r {
                        Ok(report) => {
                            let points =
                                thermal::plateau_points(samples, &report.assignment, &plan);
                            let _ = ttx.send((report.model, points));
                            Ok(Box::new(report.reference))
                        }
                        Err(ThermalRefusal::Thermal(e)) => {
                            Err(e.into_iter().map(Refusal::Thermal).collect())
                        }
                        Err(ThermalRefusal::Fit(
                            crate::calib::estimate::fit::FitError::Refused(r),
                        )) => Err(r),
                    }
                });
                let _ = tx.send(r);
            });
        self.fit_started = true;
        self.thermal.model = None;
        self.thermal.pending = Some(trx);
        self.fit = match spawned {
            Ok(_) => FitState::Running(rx),
            Err(e) => FitState::Failed(format!("could not start the fit: {e}")),
        };
    }
}

/// Run `fit` on the whole capture, read on this (the fit's) thread.
fn fit_on(
    whole: Whole,
    fit: impl FnOnce(&core::Samples) -> Result<Box<FitReport>, Vec<Refusal>>,
) -> Result<Fitted, SamplesError> {
    let read = matches!(whole, Whole::Recording { .. });
    let samples = whole.load()?;
    let result = fit(&samples);
    Ok(Fitted {
        result,
        read_back: read.then_some(samples),
    })
}
