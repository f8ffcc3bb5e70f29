//! The exact-ground-truth cases (`exact_cases/mod.rs`) on an OpenGL adapter, which users without
//! a Vulkan driver get (Mesa's llvmpipe here; `.ci/run` installs it). Where the machine has no
//! OpenGL adapter at all, each case says so and passes: there is nothing to check.

use svdist_renderer::{Backends, RenderError, Renderer};

#[macro_use]
mod exact_cases;

fn have_gl() -> bool {
    match Renderer::on(Backends::GL, Default::default()) {
        Ok(_) => true,
        Err(RenderError::NoAdapter(e)) => {
            eprintln!("no OpenGL adapter on this machine ({e}); the GL cases are skipped");
            false
        }
        Err(e) => panic!("an OpenGL adapter exists and fails: {e}"),
    }
}

macro_rules! on_opengl {
    ($($case:ident),* $(,)?) => {
        $(
            #[test]
            fn $case() {
                if have_gl() {
                    exact_cases::$case(Some(Backends::GL));
                }
            }
        )*
    };
}

every_case!(on_opengl);
