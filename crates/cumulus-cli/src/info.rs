//! `cumulus info`: the adapter the renderer picks and what it offers.

pub fn run() -> anyhow::Result<()> {
    let ctx = cumulus::gpu::GpuContext::new()?;
    let i = &ctx.info;
    let l = ctx.device.limits();
    println!("adapter:      {}", i.name);
    println!("backend:      {:?}", i.backend);
    println!("device type:  {:?}", i.device_type);
    println!("driver:       {} {}", i.driver, i.driver_info);
    println!("chosen by:    {:?}", ctx.choice);
    println!("features:     {:?}", ctx.device.features());
    println!(
        "timestamps:   {}",
        if ctx.has_timestamps() { "yes (per-pass GPU timing)" } else { "no (bench reports wall time only)" }
    );
    println!("limits the renderer depends on:");
    println!("  max_texture_dimension_2d            {}", l.max_texture_dimension_2d);
    println!("  max_texture_dimension_3d            {}", l.max_texture_dimension_3d);
    println!("  max_storage_textures_per_stage      {}", l.max_storage_textures_per_shader_stage);
    println!("  max_storage_buffer_binding_size     {}", l.max_storage_buffer_binding_size);
    println!("  max_buffer_size                     {}", l.max_buffer_size);
    println!("  max_compute_workgroup_storage_size  {}", l.max_compute_workgroup_storage_size);
    println!("  max_compute_invocations_per_group   {}", l.max_compute_invocations_per_workgroup);
    println!("  max_compute_workgroups_per_dim      {}", l.max_compute_workgroups_per_dimension);
    println!("  max_bind_groups                     {}", l.max_bind_groups);
    Ok(())
}
