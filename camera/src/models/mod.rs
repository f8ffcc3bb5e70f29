//! One file per projection model.

pub mod double_sphere;
pub mod eucm;
pub mod kannala_brandt;
pub mod pinhole;
pub mod radial_poly;
pub mod stereographic;
pub mod ucm;

pub use double_sphere::DoubleSphere;
pub use eucm::Eucm;
pub use kannala_brandt::KannalaBrandt;
pub use pinhole::Pinhole;
pub use radial_poly::RadialPoly;
pub use stereographic::Stereographic;
pub use ucm::Ucm;
