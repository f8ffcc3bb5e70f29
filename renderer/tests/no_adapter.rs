//! Without any usable adapter the renderer says what to install, instead of panicking.
//! (Its own test binary: the environment variable would leak into other tests' threads.)

#[test]
fn no_adapter_is_a_clear_error() {
    // A backend that does not exist on this platform leaves wgpu with no adapter at all.
    let backend = if cfg!(target_os = "macos") { "dx12" } else { "metal" };
    // SAFETY: this test binary has a single test, so no other thread reads the environment.
    unsafe { std::env::set_var("WGPU_BACKEND", backend) };
    let err = svdist_renderer::Renderer::new(Default::default())
        .err()
        .expect("a renderer without an adapter");
    let msg = err.to_string();
    assert!(
        msg.contains("no graphics adapter") && msg.contains("mesa-vulkan-drivers"),
        "{msg}"
    );
}
