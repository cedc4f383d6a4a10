//! Pictures drawn for the wizard (assets/, made by assets/poses/draw.py), embedded in the binary
//! so a fresh machine needs no files beside it.

use crate::calib::core::axis::SignedAxis;

const POSES: [&[u8]; 6] = [
    include_bytes!("../../../assets/poses/pose_px.png"),
    include_bytes!("../../../assets/poses/pose_mx.png"),
    include_bytes!("../../../assets/poses/pose_py.png"),
    include_bytes!("../../../assets/poses/pose_my.png"),
    include_bytes!("../../../assets/poses/pose_pz.png"),
    include_bytes!("../../../assets/poses/pose_mz.png"),
];

fn index(pose: SignedAxis) -> usize {
    2 * pose.index + usize::from(!pose.positive)
}

fn decode(bytes: &[u8]) -> Option<egui::ColorImage> {
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png).ok()?;
    let rgba = img.to_rgba8();
    let size = [rgba.width() as usize, rgba.height() as usize];
    Some(egui::ColorImage::from_rgba_unmultiplied(
        size,
        rgba.as_raw(),
    ))
}

/// The picture of the unit in `pose`, uploaded once per context; `None` if it would not decode
/// (the tile then draws a plain box).
pub fn pose(ctx: &egui::Context, pose: SignedAxis) -> Option<egui::TextureHandle> {
    let id = egui::Id::unique(("pose picture", index(pose)));
    if let Some(t) = ctx.data(|d| d.get_temp::<egui::TextureHandle>(id)) {
        return Some(t);
    }
    let image = decode(POSES[index(pose)])?;
    let t = ctx.load_texture(format!("pose {pose}"), image, egui::TextureOptions::LINEAR);
    ctx.data_mut(|d| d.insert_temp(id, t.clone()));
    Some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pose_picture_decodes_at_its_drawn_size() {
        for pose in SignedAxis::ALL {
            let img = decode(POSES[index(pose)]).expect("decodes");
            assert_eq!(img.size, [240, 170], "{pose}");
        }
        let mut seen: Vec<usize> = SignedAxis::ALL.iter().map(|&p| index(p)).collect();
        seen.sort();
        assert_eq!(seen, vec![0, 1, 2, 3, 4, 5]);
    }
}
