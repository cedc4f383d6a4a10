//! The wizard's colours and row height, shared by every page.

use egui::Color32;

/// Captured, passed, fitted: green.
pub const DONE: Color32 = Color32::from_rgb(60, 160, 90);

/// Being held now, or a warning: amber.
pub const HOLDING: Color32 = Color32::from_rgb(220, 170, 40);

/// Not captured yet: grey.
pub const TODO: Color32 = Color32::from_rgb(90, 90, 100);

/// Refused, failed, over its limit: red.
pub const REJECTED: Color32 = Color32::from_rgb(200, 70, 50);

/// A hold a lost port broke: orange.
pub const INTERRUPTED: Color32 = Color32::from_rgb(200, 120, 40);

/// Height of one message row: rows keep it whether they hold text or not, so nothing jumps.
pub const ROW: f32 = 22.0;

/// Highlight of the plateau under way.
pub const CURRENT: Color32 = Color32::from_rgb(255, 200, 60);
