//! The exact-ground-truth cases (`exact_cases/mod.rs`) on the adapter `Renderer::new` picks.

#[macro_use]
mod exact_cases;

macro_rules! on_the_default_adapter {
    ($($case:ident),* $(,)?) => {
        $(
            #[test]
            fn $case() {
                exact_cases::$case(None);
            }
        )*
    };
}

every_case!(on_the_default_adapter);
