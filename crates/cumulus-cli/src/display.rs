//! One display transform for images compared side by side (references, renders, contact
//! sheets): the scene's exposure, the ACES filmic fit (Narkowicz 2016) and sRGB encoding, on
//! the CPU, so every image of a comparison is shown the same way.

/// sRGB RGBA8 pixels of linear radiance `rgb` under `scene`'s exposure.
pub fn tonemap(rgb: &[[f32; 3]], scene: &cumulus_core::Scene) -> Vec<[u8; 4]> {
    let exposure = scene.render.exposure();
    rgb.iter()
        .map(|p| {
            let [r, g, b] = p.map(|v| {
                let x = (v * exposure).max(0.0);
                let y = if x.is_finite() {
                    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let s = if y <= 0.003_130_8 { 12.92 * y } else { 1.055 * y.powf(1.0 / 2.4) - 0.055 };
                (s * 255.0).round() as u8
            });
            [r, g, b, 255]
        })
        .collect()
}
