//! The sphere of orientations as two hemispheres seen from outside: where the still
//! accelerometer pointed (up, in the sensor frame) in each captured window, a dot each, and
//! where it points now. Seen from +z the upper one has x to the right and y up; seen from −z
//! the lower one has x to the right and y down, so both are views from outside.

use egui::{Color32, Pos2, Stroke, Vec2};
use nalgebra::Vector3;

/// One dot on the globe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dot {
    /// Unit direction in the sensor frame.
    pub direction: Vector3<f64>,
    /// Its colour (captured, holding, refused).
    pub colour: Color32,
    /// Drawn as a ring (the live direction) rather than a filled dot.
    pub ring: bool,
}

/// Where a direction goes on which hemisphere: 0 the upper (z ≥ 0), 1 the lower.
pub fn place(d: &Vector3<f64>) -> (usize, Vec2) {
    if d.z >= 0.0 {
        (0, Vec2::new(d.x as f32, -d.y as f32))
    } else {
        (1, Vec2::new(d.x as f32, d.y as f32))
    }
}

fn disc(
    p: &egui::Painter,
    c: Pos2,
    r: f32,
    labels: [&str; 2],
    ink: Color32,
    tint: Option<Color32>,
) {
    let [title, down] = labels;
    match tint {
        Some(t) => {
            p.circle_filled(c, r, t.gamma_multiply(0.3));
            p.circle_stroke(c, r, Stroke::new(3.0, t));
        }
        None => {
            p.circle_filled(c, r, ink.gamma_multiply(0.08));
            p.circle_stroke(c, r, Stroke::new(1.5, ink.gamma_multiply(0.6)));
        }
    }
    // 45° from the pole, seen from outside (orthographic: sin 45°).
    p.circle_stroke(
        c,
        r * std::f32::consts::FRAC_1_SQRT_2,
        Stroke::new(1.0, ink.gamma_multiply(0.25)),
    );
    let faint = Stroke::new(1.0, ink.gamma_multiply(0.25));
    p.line_segment([c - Vec2::X * r, c + Vec2::X * r], faint);
    p.line_segment([c - Vec2::Y * r, c + Vec2::Y * r], faint);
    let font = egui::FontId::proportional(13.0);
    p.text(
        c + Vec2::new(r + 4.0, 0.0),
        egui::Align2::LEFT_CENTER,
        "x",
        font.clone(),
        ink,
    );
    p.text(
        c - Vec2::new(0.0, r + 4.0),
        egui::Align2::CENTER_BOTTOM,
        down,
        font.clone(),
        ink,
    );
    p.text(
        c + Vec2::new(0.0, r + 6.0),
        egui::Align2::CENTER_TOP,
        title,
        font,
        ink,
    );
}

/// Draw both hemispheres, `radius` points each, with `dots` on them.
pub fn ui(ui: &mut egui::Ui, radius: f32, dots: &[Dot]) -> egui::Response {
    tinted(ui, radius, dots, None)
}

/// [`ui`] with both hemispheres filled and ringed in `tint` (the sphere as a whole done).
pub fn tinted(
    ui: &mut egui::Ui,
    radius: f32,
    dots: &[Dot],
    tint: Option<Color32>,
) -> egui::Response {
    let size = egui::vec2(4.0 * radius + 90.0, 2.0 * radius + 50.0);
    let (rect, response) = ui.allocate_exact_size(size, egui::Sense::hover());
    let p = ui.painter_at(rect);
    let ink = ui.visuals().text_color();
    let centres = [
        rect.left_top() + Vec2::new(radius + 15.0, radius + 20.0),
        rect.left_top() + Vec2::new(3.0 * radius + 60.0, radius + 20.0),
    ];
    disc(
        &p,
        centres[0],
        radius,
        ["upper: +z, seen from above", "y"],
        ink,
        tint,
    );
    disc(
        &p,
        centres[1],
        radius,
        ["lower: −z, seen from below", "−y"],
        ink,
        tint,
    );
    for d in dots {
        let (k, xy) = place(&d.direction);
        let at = centres[k] + xy * radius;
        if d.ring {
            p.circle_stroke(at, 7.0, Stroke::new(2.5, d.colour));
        } else {
            p.circle_filled(at, 5.0, d.colour);
            p.circle_stroke(at, 5.0, Stroke::new(1.0, Color32::BLACK));
        }
    }
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_direction_lands_on_its_hemisphere_seen_from_outside() {
        // +x lies on the rim of both views, to the right.
        let (k, xy) = place(&Vector3::new(1.0, 0.0, 0.0));
        assert_eq!((k, xy), (0, Vec2::new(1.0, 0.0)));
        // +y up on the upper view (screen y grows down), down on the lower one.
        let (k, xy) = place(&Vector3::new(0.0, 0.6, 0.8));
        assert_eq!(k, 0);
        assert!(xy.y < 0.0);
        let (k, xy) = place(&Vector3::new(0.0, 0.6, -0.8));
        assert_eq!(k, 1);
        assert!(xy.y > 0.0);
        // The poles at the centres.
        assert_eq!(place(&Vector3::new(0.0, 0.0, -1.0)), (1, Vec2::ZERO));
    }
}
