//! The start-up self-check. A driver can compile every shader, report no error and still draw
//! nothing (Mesa's llvmpipe through OpenGL does exactly that), which would write a dataset of sky
//! with exit code 0. So before an adapter renders anything a user keeps, it renders a scene whose
//! every pixel has an analytic answer, and is refused if one pixel disagrees.

use glam::{DVec2, DVec3, Vec3};
use svdist_camera::{Camera, Pose, Stereographic};
use svdist_scenes::{Mesh, Motion, Scene, SemanticClass, Texture};

use crate::error::RenderError;
use crate::renderer::{Renderer, View};

/// The box's half-size, in multiples of the near distance, so that the check holds for any near.
const HALF_IN_NEARS: f64 = 100.0;
/// Relative distance error allowed: f32 vertices and an f32 ray-triangle intersection.
const TOLERANCE: f64 = 1e-4;
const CLASS: SemanticClass = SemanticClass::Curb;
const COLOUR: [u8; 4] = [200, 40, 120, 255];

/// Renders the camera off-centre inside a closed box (all six cube faces, since the lens sees
/// beyond 125.26°) and compares every pixel with the ray-box distance, class, instance and the
/// box's unshaded colour.
pub(crate) fn check(renderer: &mut Renderer) -> Result<(), String> {
    let half = HALF_IN_NEARS * renderer.settings().near;
    let mut scene = Scene::empty();
    // Unshaded, so that every pixel's colour is the texture's, exactly.
    scene.lighting.ambient = [1.0; 3];
    scene.lighting.sun_color = [0.0; 3];
    let size = Vec3::splat(2.0 * half as f32);
    let instance = scene.add_object(
        Mesh::cuboid(size).flipped(),
        Texture::solid(COLOUR),
        [1.0; 4],
        CLASS,
        Motion::Static(Pose::IDENTITY),
        "self-check box",
    );
    let id = scene.instances[instance].id;
    let camera = Camera::new(Stereographic {
        fx: 9.0,
        fy: 9.0,
        cx: 23.5,
        cy: 17.5,
        width: 48,
        height: 36,
    })
    .map_err(|e| e.to_string())?;
    let centre = DVec3::new(0.31, -0.17, 0.09) * half;
    let pose = Pose::new(glam::DQuat::from_euler(glam::EulerRot::ZYX, 0.4, 0.3, 0.2), centre);
    let gpu_scene = renderer.upload(&scene).map_err(|e| e.to_string())?;
    let view = View {
        lens: &camera,
        camera_to_world: pose,
    };
    let frame = renderer
        .render_one(&gpu_scene, &scene, 0.0, view)
        .map_err(|e| e.to_string())?;
    let mut seen = 0;
    for v in 0..frame.height {
        for u in 0..frame.width {
            let i = frame.index(u, v);
            let Some(ray) = camera.unproject(DVec2::new(u as f64, v as f64)) else {
                if frame.valid[i] {
                    return Err(format!("pixel ({u}, {v}) beyond the lens's field of view is valid"));
                }
                continue;
            };
            seen += 1;
            if !frame.valid[i] {
                return Err(format!(
                    "pixel ({u}, {v}) sees no surface, inside a closed box ({} of {} pixels checked)",
                    seen - 1,
                    frame.width * frame.height
                ));
            }
            let expected = box_distance(centre, pose.transform_vector(ray), half);
            let got = frame.distance[i] as f64;
            if (got - expected).abs() > TOLERANCE * expected {
                return Err(format!(
                    "pixel ({u}, {v}): distance {got} m, the exact answer is {expected} m"
                ));
            }
            if frame.class[i] != CLASS.id() || frame.instance[i] != id {
                return Err(format!(
                    "pixel ({u}, {v}): class {} instance {}, expected class {} instance {id}",
                    frame.class[i],
                    frame.instance[i],
                    CLASS.id()
                ));
            }
            let rgb = &frame.rgb[3 * i..3 * i + 3];
            if rgb.iter().zip(COLOUR).any(|(&got, want)| got.abs_diff(want) > 1) {
                return Err(format!(
                    "pixel ({u}, {v}): colour {rgb:?}, the box's unshaded colour is {:?}",
                    &COLOUR[..3]
                ));
            }
        }
    }
    if seen == 0 {
        return Err("no pixel of the check's lens sees anything".into());
    }
    Ok(())
}

/// Distance along the unit ray d from p (inside the box [-h, h]³) to the box's surface.
fn box_distance(p: DVec3, d: DVec3, h: f64) -> f64 {
    let axis = |p: f64, d: f64| {
        if d == 0.0 {
            f64::INFINITY
        } else {
            (h.copysign(d) - p) / d
        }
    };
    axis(p.x, d.x).min(axis(p.y, d.y)).min(axis(p.z, d.z))
}

/// The refusal, naming the adapter and what to do about it.
pub(crate) fn refusal(tried: Vec<(String, String)>) -> RenderError {
    let list = tried
        .iter()
        .map(|(adapter, why)| format!("  {adapter}: {why}"))
        .collect::<Vec<_>>()
        .join("\n");
    RenderError::NoWorkingAdapter(list)
}
