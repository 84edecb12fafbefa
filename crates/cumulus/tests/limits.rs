//! Sizes beyond the device's limits are errors naming the limit, never a device loss or panic.

use cumulus::Renderer;
use cumulus_core::Scene;

mod common;

#[test]
fn an_image_beyond_the_texture_limit_is_a_named_error() {
    let Some(ctx) = common::context() else { return };
    let max = ctx.device.limits().max_texture_dimension_2d;
    let scene = Scene::parse("", "test", &["clouds.enabled=false".to_owned()]).unwrap();
    let mut r = Renderer::new(&ctx.device);
    for size in [[max + 1, 16], [16, max + 1], [0, 16]] {
        let e = r.prepare(&ctx.device, &ctx.queue, &scene, size, &mut common::luts()).unwrap_err().to_string();
        assert!(e.contains(&format!("{}x{}", size[0], size[1])) && e.contains("max_texture_dimension_2d"), "{e}");
    }
    // The renderer is still usable after the refusals.
    r.prepare(&ctx.device, &ctx.queue, &scene, [16, 16], &mut common::luts()).unwrap();
}
