#!/usr/bin/env python3
"""svdist's renderer against Blender Cycles, side by side, on one view.

    pip install bpy==5.0.1 numpy OpenEXR     # Blender as a Python module (Python 3.11)
    python3 bench/blender/compare.py --size 640x483

1. Runs `cargo run --release -p svdist-bench --bin render_view`: svdist renders the FV camera of
   the default parking lot (seed 0) at time t through WoodScape's front lens resized to --size,
   times it, and exports the same scene at the same t as .glb with the scene crate's glTF export.
2. Imports the .glb into Blender, puts a camera at the same pose and renders the same view with
   Cycles on the CPU: `osl` is a custom camera (an OSL camera shader) that evaluates the WoodScape
   model exactly; `poly` is Cycles' built-in Fisheye Lens Polynomial with a least-squares fitted
   inverse polynomial (its residual is reported in pixels). Samples 1 and 16, denoising off,
   --threads threads, a 0.01-pixel box filter so that every sample goes through the pixel centre.
3. Compares per pixel: distance (median and p99 relative difference over pixels valid in both),
   object identity (% of pixels valid in either whose instance ids differ), and where each
   Cycles hit projects back through the exact lens (pixels), and the time ratio Cycles / svdist.
4. Colour (`--rgb-samples`, default 256; 0 skips it): every material becomes an emission of
   svdist's own shading (base colour × texture × (ambient + sun·N·L), the sky behind), so that
   Cycles with the exact camera, a one-pixel box filter and many samples gives the pixel-area
   mean of the same image: the reference for svdist's anti-aliasing and texture filtering. PSNR
   of svdist's RGB against it, over all pixels, over pixels on an id edge and over the rest.

Writes bench/results/blender.json and prints a table.
"""

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--size", default="640x483", help="WxH")
    p.add_argument("--lens", default="front", help="`front` or `set:N` (render_view's --lens)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time", type=float, default=2.0, help="seconds along the ego trajectory")
    p.add_argument("--samples", default="1,16", help="Cycles samples per pixel to time")
    p.add_argument("--cameras", default="osl,poly", help="Cycles camera models: osl, poly")
    p.add_argument("--repeats", type=int, default=3, help="timed Cycles renders per setting (after a warm-up)")
    p.add_argument("--frames", type=int, default=10, help="timed svdist frames (after a warm-up)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--device", default="CPU", help="Cycles device: CPU, or OPTIX / CUDA on a GPU machine")
    p.add_argument("--work", default="bench/results/blender", help="folder for the images")
    p.add_argument("--out", default="bench/results/blender.json")
    p.add_argument("--skip-svdist", action="store_true", help="reuse the svdist outputs already in --work")
    p.add_argument("--rgb-samples", type=int, default=256, help="Cycles samples of the colour reference (0: none)")
    return p.parse_args()


# ---------------------------------------------------------------------------------------------
# The WoodScape radial polynomial in numpy (f64), the same convention as svdist-camera.


class Lens:
    def __init__(self, k):
        self.k = [k["k1"], k["k2"], k["k3"], k["k4"]]
        self.w, self.h = int(k["width"]), int(k["height"])
        self.cx = self.w / 2 - 0.5 + k["cx_offset"]
        self.cy = self.h / 2 - 0.5 + k["cy_offset"]
        self.aspect = k["aspect_ratio"]

    def rho(self, t):
        k1, k2, k3, k4 = self.k
        return t * (k1 + t * (k2 + t * (k3 + t * k4)))

    def drho(self, t):
        k1, k2, k3, k4 = self.k
        return k1 + t * (2 * k2 + t * (3 * k3 + t * 4 * k4))

    def theta(self, rho):
        t = rho / self.k[0]
        for _ in range(60):
            t = t - (self.rho(t) - rho) / self.drho(t)
        return t

    def unproject(self, u, v):
        mx, my = u - self.cx, (v - self.cy) / self.aspect
        r = np.hypot(mx, my)
        t = self.theta(r)
        s = np.where(r > 0, np.sin(t) / np.maximum(r, 1e-300), 0.0)
        return np.stack([mx * s, my * s, np.cos(t)], axis=-1), t

    def project(self, p):
        """Camera-frame points (OpenCV axes), ...x3 → pixels ...x2."""
        chi = np.hypot(p[..., 0], p[..., 1])
        t = np.arctan2(chi, p[..., 2])
        r = self.rho(t)
        s = np.where(chi > 0, r / np.maximum(chi, 1e-300), 0.0)
        return np.stack([p[..., 0] * s + self.cx, p[..., 1] * s * self.aspect + self.cy], axis=-1)


def quat_to_mat(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


# svdist world (z up) → glTF (y up): the export's root node, the inverse of the scene crate's
# y_up_to_z_up (columns (0,1,0), (0,0,1), (1,0,0)). glTF → Blender (z up): Blender's importer,
# (x, y, z) → (x, −z, y). Their product takes svdist world points to Blender world points.
Y_UP_TO_Z_UP = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
GLTF_TO_BLENDER = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)
SVDIST_TO_BLENDER = GLTF_TO_BLENDER @ Y_UP_TO_Z_UP.T
# OpenCV camera axes (x right, y down, z forward) → Blender camera axes (x right, y up, −z forward).
CV_TO_BLENDER_CAM = np.diag([1.0, -1.0, -1.0])


# ---------------------------------------------------------------------------------------------
# Cycles cameras.

OSL_CAMERA = """
// The WoodScape radial polynomial, exactly: pixel (pu, pv) with its origin at the centre of the
// top-left pixel; rho(theta) = k1 theta + k2 theta^2 + k3 theta^3 + k4 theta^4 inverted by Newton.
shader svdist_woodscape(
    output point position = 0,
    output vector direction = vector(0, 0, 1),
    output color throughput = 1)
{{
    point r = camera_shader_raster_position();
    float pu = r[0] * {w} - 0.5;
    float pv = (1.0 - r[1]) * {h} - 0.5;   // raster y grows upwards
    float mx = pu - {cx:.10f};
    float my = (pv - {cy:.10f}) / {aspect:.10f};
    float rho = hypot(mx, my);
    float t = rho / {k1:.10f};
    for (int i = 0; i < 12; i++) {{
        float f = t * ({k1:.10f} + t * ({k2:.10f} + t * ({k3:.10f} + t * {k4:.10f}))) - rho;
        float d = {k1:.10f} + t * (2.0 * {k2:.10f} + t * (3.0 * {k3:.10f} + t * 4.0 * {k4:.10f}));
        t = clamp(t - f / d, 0.0, 3.14159265);
    }}
    if (t > {theta_max:.10f}) {{
        throughput = 0;
        return;
    }}
    float s = rho > 0.0 ? sin(t) / rho : 0.0;
    // Cycles' camera space: x right, y up, z forward.
    direction = vector(mx * s, -my * s, cos(t));
}}
"""


def fit_inverse_poly(lens, theta_max, sensor_mm):
    """θ(r_mm) ≈ c1 r + … + c4 r⁴ over the image's radii, least squares weighted by dρ/dθ so that
    the residual is in pixels. c0 is held at 0: a free constant term lowers the RMS a little but
    puts the whole image centre about half a pixel off. Returns Cycles' k0..k4
    (θ = −(k0 + k1 r + …)) and the residual."""
    corners = [(-0.5, -0.5), (lens.w - 0.5, -0.5), (-0.5, lens.h - 0.5), (lens.w - 0.5, lens.h - 0.5)]
    r_max = max(math.hypot(u - lens.cx, (v - lens.cy) / lens.aspect) for u, v in corners)
    r_max = min(r_max, lens.rho(theta_max))
    mm = sensor_mm / lens.w  # millimetres per pixel
    r = np.linspace(0, r_max, 2000)
    t = lens.theta(r)
    wgt = lens.drho(t)
    a = np.stack([(r * mm) ** i for i in range(1, 5)], axis=1)
    c, *_ = np.linalg.lstsq(a * wgt[:, None], t * wgt, rcond=None)
    t_fit = a @ c
    err_px = lens.rho(t_fit) - r
    return [0.0] + [-x for x in c], {
        "max_px": float(np.abs(err_px).max()),
        "rms_px": float(np.sqrt(np.mean(err_px**2))),
        "at_r_max_px": float(err_px[-1]),
        "r_max_px": float(r_max),
    }


def setup_blender(view, work, args):
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    t0 = time.perf_counter()
    bpy.ops.import_scene.gltf(filepath=str(work / "scene.glb"))
    import_s = time.perf_counter() - t0
    scene = bpy.context.scene

    # Instance ids: the export puts them in each node's extras, which the importer keeps as custom
    # properties; Cycles' object index pass reports pass_index.
    by_id = {}
    for obj in scene.objects:
        if "instance_id" in obj.keys():
            obj.pass_index = int(obj["instance_id"])
            by_id[int(obj["instance_id"])] = obj
    # The conversion check: instance origins, svdist world → Blender world.
    # The conversion check: instance origins and world bounding boxes of their vertices, svdist
    # world → Blender world.
    worst = 0.0
    for inst in view["check"]["instances"]:
        obj = by_id[inst["instance_id"]]
        want = SVDIST_TO_BLENDER @ np.array(inst["pose"]["translation"])
        worst = max(worst, float(np.abs(want - np.array(obj.matrix_world.translation)).max()))
        co = np.empty(3 * len(obj.data.vertices))
        obj.data.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        mw = np.array(obj.matrix_world)
        world = co @ mw[:3, :3].T + mw[:3, 3]
        lo, hi = (SVDIST_TO_BLENDER @ np.array(b) for b in inst["world_bounds"])
        want_lo, want_hi = np.minimum(lo, hi), np.maximum(lo, hi)
        worst = max(worst, float(np.abs(world.min(0) - want_lo).max()), float(np.abs(world.max(0) - want_hi).max()))
    print(f"coordinate check: {len(view['check']['instances'])} instances, worst difference {worst:.2e} m")
    if worst > 1e-3:
        raise SystemExit(f"coordinate conversion check failed: instances differ by {worst} m")

    # Lighting from the root node's extras (only the RGB preview depends on it).
    world_node = bpy.data.objects.get("svdist_world")
    extras = dict(world_node.items()) if world_node else {}
    sky = list(extras.get("sky_color", [0.5, 0.6, 0.8]))
    world = bpy.data.worlds.new("sky")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (*sky, 1.0)
    scene.world = world
    if "sun_direction" in extras:
        sun = bpy.data.lights.new("sun", "SUN")
        sun.energy = 3.0
        sun_obj = bpy.data.objects.new("sun", sun)
        scene.collection.objects.link(sun_obj)
        d = SVDIST_TO_BLENDER @ np.array(list(extras["sun_direction"]))
        # A sun lamp shines along its −Z axis; point −Z away from the sun direction.
        import mathutils

        sun_obj.rotation_euler = mathutils.Vector(tuple(d)).to_track_quat("Z", "Y").to_euler()

    # The camera at svdist's camera → world pose.
    pose = view["camera_to_world"]
    r_cv = quat_to_mat(pose["quaternion_xyzw"])
    m = np.eye(4)
    m[:3, :3] = SVDIST_TO_BLENDER @ r_cv @ CV_TO_BLENDER_CAM
    m[:3, 3] = SVDIST_TO_BLENDER @ np.array(pose["translation"])
    import mathutils

    cam_data = bpy.data.cameras.new("FV")
    cam = bpy.data.objects.new("FV", cam_data)
    scene.collection.objects.link(cam)
    cam.matrix_world = mathutils.Matrix(m.tolist())
    scene.camera = cam
    cam_data.clip_start = view["near"]
    cam_data.clip_end = 1e4

    w, h = view["intrinsics"]["width"], view["intrinsics"]["height"]
    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.threads_mode = "FIXED"
    r.threads = args.threads
    r.use_persistent_data = True  # keep the synced scene and BVH between renders
    r.film_transparent = False
    c = scene.cycles
    c.device = "CPU" if args.device == "CPU" else "GPU"
    if args.device != "CPU":
        prefs = bpy.context.preferences.addons["cycles"].preferences
        prefs.compute_device_type = args.device
        prefs.get_devices()
        for d in prefs.devices:
            d.use = d.type == args.device
    c.use_denoising = False
    c.use_adaptive_sampling = False
    c.pixel_filter_type = "BOX"
    c.filter_width = 0.01
    c.seed = 0
    scene.view_settings.view_transform = "Standard"
    vl = scene.view_layers[0]
    vl.use_pass_z = True
    vl.use_pass_object_index = True
    vl.use_pass_position = True
    r.image_settings.media_type = "MULTI_LAYER_IMAGE"
    r.image_settings.file_format = "OPEN_EXR_MULTILAYER"
    r.image_settings.color_depth = "32"
    r.image_settings.exr_codec = "ZIP"
    names = {i: o.name for i, o in by_id.items()}
    return import_s, cam_data, m, names


def set_camera(cam_data, kind, lens, view, work):
    import bpy

    theta_max = view["theta_max"]
    if kind == "osl":
        src = OSL_CAMERA.format(
            w=lens.w,
            h=lens.h,
            cx=lens.cx,
            cy=lens.cy,
            aspect=lens.aspect,
            k1=lens.k[0],
            k2=lens.k[1],
            k3=lens.k[2],
            k4=lens.k[3],
            theta_max=theta_max,
        )
        path = work / "svdist_woodscape.osl"
        path.write_text(src)
        # Cycles' add-on compiles the shader with oslquery, which the bpy wheel ships in its own
        # site-packages, not on sys.path.
        site = Path(bpy.utils.resource_path("LOCAL")) / "python" / "lib"
        site = site / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
        if str(site) not in sys.path:
            sys.path.append(str(site))
        import cycles.osl

        text = bpy.data.texts.new("svdist_woodscape.osl")
        text.from_string(src)
        cam_data.type = "CUSTOM"
        cam_data.custom_mode = "INTERNAL"
        cam_data.custom_shader = text
        # The UI compiles the shader when it is picked; compile it here too, to see the errors.

        errors = []
        cycles.osl.update_custom_camera_shader(cam_data, lambda kind, msg: errors.append((kind, msg)))
        if not cam_data.custom_bytecode or any("ERROR" in k for k, _ in errors):
            raise SystemExit(f"the OSL camera did not compile: {errors}")
        return None
    sensor = 36.0
    k, fit = fit_inverse_poly(lens, theta_max, sensor)
    cam_data.type = "PANO"
    cam_data.panorama_type = "FISHEYE_LENS_POLYNOMIAL"
    cam_data.sensor_fit = "HORIZONTAL"
    cam_data.sensor_width = sensor
    cam_data.sensor_height = sensor * lens.h / lens.w
    cam_data.fisheye_fov = 2 * theta_max
    (
        cam_data.fisheye_polynomial_k0,
        cam_data.fisheye_polynomial_k1,
        cam_data.fisheye_polynomial_k2,
        cam_data.fisheye_polynomial_k3,
        cam_data.fisheye_polynomial_k4,
    ) = k
    # The principal point: Cycles' polynomial is centred on the image; shift moves it. For a
    # panoramic camera the shift is a fraction of each side (not of the larger side, as for a
    # perspective camera: measured, a y shift in units of the width left the image 0.38 px off),
    # and raster y grows upwards while v grows downwards.
    cam_data.shift_x = -(lens.cx - (lens.w / 2 - 0.5)) / lens.w
    cam_data.shift_y = (lens.cy - (lens.h / 2 - 0.5)) / lens.h
    fit["k"] = k
    fit["sensor_width_mm"] = sensor
    return fit


def read_exr(path):
    import OpenEXR

    # Blender 5.0 writes one part per pass; EXR rows run top to bottom, as svdist's do.
    f = OpenEXR.File(str(path), separate_channels=True)
    return {name: np.asarray(c.pixels, dtype=np.float32) for part in f.parts for name, c in part.channels.items()}


def find(ch, *suffixes):
    for s in suffixes:
        for name, v in ch.items():
            if name.endswith(s):
                return v
    raise KeyError(f"no channel ending in {suffixes}; have {sorted(ch)}")


def compare(view, work, ch, lens, m_cam, names):
    w, h = lens.w, lens.h
    d_sv = np.fromfile(work / "distance.f32", dtype="<f4").reshape(h, w).astype(np.float64)
    id_sv = np.fromfile(work / "instance.u16", dtype="<u2").reshape(h, w).astype(np.int64)
    ok_sv = np.fromfile(work / "valid.u8", dtype=np.uint8).reshape(h, w) > 0

    pos = np.stack([find(ch, "Position.X"), find(ch, "Position.Y"), find(ch, "Position.Z")], axis=-1)
    id_cy = np.rint(find(ch, "Object Index.X", "IndexOB.X")).astype(np.int64)
    depth = find(ch, "Depth.Z", "Depth.V").astype(np.float64)
    ok_cy = id_cy > 0
    centre = m_cam[:3, 3]
    d_cy = np.linalg.norm(pos.astype(np.float64) - centre, axis=-1)

    both = ok_sv & ok_cy
    rel = np.abs(d_cy[both] - d_sv[both]) / d_sv[both]
    either = ok_sv | ok_cy
    id_diff = (id_sv != id_cy) & either
    # Where Cycles' hit point projects through the exact lens, against its pixel centre.
    r_cam = (m_cam[:3, :3] @ CV_TO_BLENDER_CAM).T  # Blender world → OpenCV camera axes
    p_cam = (pos.astype(np.float64) - centre) @ r_cam.T
    px = lens.project(p_cam)
    vv, uu = np.mgrid[0:h, 0:w]
    reproj = np.hypot(px[..., 0] - uu, px[..., 1] - vv)[ok_cy]
    # Cycles' depth pass against the Euclidean distance from its own position pass.
    depth_rel = np.abs(depth[ok_cy] - d_cy[ok_cy]) / d_cy[ok_cy]
    # Where the ids differ: which renderer saw the nearer surface, whether the pixel lies on an id
    # edge (a 3×3 neighbourhood in svdist's map with another id), and the commonest pairs.
    pad = np.pad(id_sv, 1, mode="edge")
    edge = np.zeros_like(ok_sv)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            edge |= pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] != id_sv
    diff_both = id_diff & both
    pairs = {}
    for a, b in zip(id_sv[id_diff], id_cy[id_diff]):
        key = f"{names.get(int(a), 'none')} -> {names.get(int(b), 'none')}"
        pairs[key] = pairs.get(key, 0) + 1
    top = dict(sorted(pairs.items(), key=lambda kv: -kv[1])[:8])
    same_far = both & (id_sv == id_cy) & (np.abs(d_cy - d_sv) > 0.01 * d_sv)
    return {
        "pixels": w * h,
        "valid_svdist": int(ok_sv.sum()),
        "valid_cycles": int(ok_cy.sum()),
        "valid_both": int(both.sum()),
        "validity_disagree": int((ok_sv != ok_cy).sum()),
        "distance_rel_median": float(np.median(rel)),
        "distance_rel_p99": float(np.percentile(rel, 99)),
        "distance_rel_mean": float(rel.mean()),
        "distance_rel_over_1pct": float((rel > 0.01).mean()),
        "identity_disagree_pct": float(100 * id_diff.sum() / max(either.sum(), 1)),
        "identity_disagree_pixels": int(id_diff.sum()),
        "identity_disagree_both_valid_pct": float(100 * (id_diff & both).sum() / max(both.sum(), 1)),
        "identity_disagree_cycles_nearer": int((diff_both & (d_cy < d_sv)).sum()),
        "identity_disagree_svdist_nearer": int((diff_both & (d_sv < d_cy)).sum()),
        "identity_disagree_on_edge": int((id_diff & edge).sum()),
        "identity_disagree_pairs_svdist_to_cycles": top,
        "same_id_distance_over_1pct": int(same_far.sum()),
        "same_id_distance_over_1pct_cycles_nearer": int((same_far & (d_cy < d_sv)).sum()),
        "reprojection_px_median": float(np.median(reproj)),
        "reprojection_px_p99": float(np.percentile(reproj, 99)),
        "reprojection_px_max": float(reproj.max()),
        "depth_pass_vs_euclidean_rel_median": float(np.median(depth_rel)),
        "depth_pass_vs_euclidean_rel_p99": float(np.percentile(depth_rel, 99)),
    }, (d_cy, id_cy, ok_cy)


def matched_shading(extras):
    """Every material as an emission of svdist's shading: base colour × texture × (ambient +
    sun_color · max(N·L, 0)), N the shading normal (Cycles turns it towards the ray, as svdist
    does), L towards the sun. No light then reaches a surface from anywhere else, so a camera
    ray's value is that surface's colour, or the sky's."""
    import bpy

    sun = SVDIST_TO_BLENDER @ np.array(list(extras["sun_direction"]), dtype=np.float64)
    sun /= np.linalg.norm(sun)
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        nt = mat.node_tree
        bsdf = next((n for n in nt.nodes if n.type == "BSDF_PRINCIPLED"), None)
        out = next((n for n in nt.nodes if n.type == "OUTPUT_MATERIAL"), None)
        if bsdf is None or out is None:
            raise SystemExit(f"material {mat.name}: no Principled BSDF and output to replace")
        geo = nt.nodes.new("ShaderNodeNewGeometry")
        ndotl = nt.nodes.new("ShaderNodeVectorMath")
        ndotl.operation = "DOT_PRODUCT"
        nt.links.new(geo.outputs["Normal"], ndotl.inputs[0])
        ndotl.inputs[1].default_value = tuple(sun)
        lit = nt.nodes.new("ShaderNodeMath")
        lit.operation = "MAXIMUM"
        nt.links.new(ndotl.outputs["Value"], lit.inputs[0])
        lit.inputs[1].default_value = 0.0
        sun_part = nt.nodes.new("ShaderNodeVectorMath")
        sun_part.operation = "SCALE"
        sun_part.inputs[0].default_value = tuple(extras["sun_color"])
        nt.links.new(lit.outputs["Value"], sun_part.inputs["Scale"])
        light = nt.nodes.new("ShaderNodeVectorMath")
        light.operation = "ADD"
        nt.links.new(sun_part.outputs["Vector"], light.inputs[0])
        light.inputs[1].default_value = tuple(extras["ambient"])
        albedo = nt.nodes.new("ShaderNodeVectorMath")
        albedo.operation = "MULTIPLY"
        base = bsdf.inputs["Base Color"]
        if base.is_linked:
            nt.links.new(base.links[0].from_socket, albedo.inputs[0])
        else:
            albedo.inputs[0].default_value = tuple(base.default_value[:3])
        nt.links.new(light.outputs["Vector"], albedo.inputs[1])
        emission = nt.nodes.new("ShaderNodeEmission")
        emission.inputs["Strength"].default_value = 1.0
        nt.links.new(albedo.outputs["Vector"], emission.inputs["Color"])
        nt.links.new(emission.outputs["Emission"], out.inputs["Surface"])


def srgb8(linear):
    """Linear light to 8-bit sRGB, as svdist's resolve writes it."""
    x = np.clip(linear, 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return np.rint(255 * s)


def psnr(a, b):
    mse = float(np.mean((a - b) ** 2)) if a.size else 0.0
    return math.inf if mse == 0 else 10 * math.log10(255**2 / mse)


def compare_rgb(work, ch, lens):
    """svdist's RGB against Cycles' colour reference: PSNR over all pixels, over pixels whose 3×3
    neighbourhood in svdist's id map holds another id (edges), and over the others."""
    from PIL import Image

    w, h = lens.w, lens.h
    sv = np.asarray(Image.open(work / "rgb.png").convert("RGB"), dtype=np.float64)
    cy = srgb8(np.stack([find(ch, f"Combined.{c}") for c in "RGB"], axis=-1).astype(np.float64))
    ids = np.fromfile(work / "instance.u16", dtype="<u2").reshape(h, w)
    pad = np.pad(ids, 1, mode="edge")
    edge = np.zeros((h, w), dtype=bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            edge |= pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] != ids
    Image.fromarray(cy.astype(np.uint8)).save(work / "cycles_osl_rgb.png")
    return {
        "psnr_db": psnr(sv, cy),
        "psnr_edges_db": psnr(sv[edge], cy[edge]),
        "psnr_interior_db": psnr(sv[~edge], cy[~edge]),
        "edge_pixels": int(edge.sum()),
        "mean_abs": float(np.abs(sv - cy).mean()),
    }


def save_previews(work, kind, d_cy, id_cy, ok_cy):
    """Cycles' distance and ids as raw arrays, like render_view's."""
    np.where(ok_cy, d_cy, 0).astype("<f4").tofile(work / f"cycles_{kind}_distance.f32")
    id_cy.astype("<u2").tofile(work / f"cycles_{kind}_instance.u16")


def main():
    args = parse_args()
    work = (ROOT / args.work).resolve()
    work.mkdir(parents=True, exist_ok=True)
    (work / ".gitignore").write_text("# images of bench/blender/compare.py: large, and made again by one command\n*\n")
    if not args.skip_svdist:
        cmd = ["cargo", "run", "--release", "-q", "-p", "svdist-bench", "--bin", "render_view", "--"]
        cmd += ["--size", args.size, "--lens", args.lens, "--seed", str(args.seed), "--time", str(args.time)]
        cmd += ["--frames", str(args.frames), "--samples", f"4,{args.samples}", "--out-dir", str(work)]
        print("+", " ".join(cmd), flush=True)
        subprocess.run(cmd, cwd=ROOT, check=True)
    view = json.loads((work / "view.json").read_text())
    lens = Lens(view["intrinsics"])
    # The numpy lens against svdist's own unprojection.
    for c in view["check"]["rays"]:
        ray, _ = lens.unproject(np.array(c["pixel"][0]), np.array(c["pixel"][1]))
        err = float(np.abs(ray - np.array(c["ray"])).max())
        if err > 1e-9:
            raise SystemExit(f"numpy lens disagrees with svdist at {c['pixel']}: {err}")

    import bpy

    import_s, cam_data, m_cam, names = setup_blender(view, work, args)
    scene = bpy.context.scene
    sv_times = {t["color_samples"]: t["median_ms"] for t in view["timings"]}
    rows = []
    for kind in args.cameras.split(","):
        fit = set_camera(cam_data, kind, lens, view, work)
        for spp in [int(s) for s in args.samples.split(",")]:
            scene.cycles.samples = spp
            scene.render.filepath = str(work / f"cycles_{kind}_{spp}spp.exr")
            t0 = time.perf_counter()
            bpy.ops.render.render(write_still=True)
            first_ms = 1e3 * (time.perf_counter() - t0)
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                bpy.ops.render.render(write_still=False)
                times.append(1e3 * (time.perf_counter() - t0))
            med = float(np.median(times))
            ch = read_exr(work / f"cycles_{kind}_{spp}spp.exr")
            agree, arrays = compare(view, work, ch, lens, m_cam, names)
            if spp == 1:
                save_previews(work, kind, *arrays)
            sv = sv_times.get(spp)
            row = {
                "camera": kind,
                "samples": spp,
                "cycles_first_render_ms": first_ms,
                "cycles_median_ms": med,
                "cycles_all_ms": times,
                "svdist_median_ms": sv,
                "svdist_color_samples": spp if sv is not None else None,
                "ratio_cycles_over_svdist": med / sv if sv else None,
                "agreement": agree,
            }
            if fit:
                row["poly_fit"] = fit
            rows.append(row)
            print(
                f"{kind} {spp:>2} spp: Cycles {med:8.0f} ms (first {first_ms:.0f} ms), svdist {sv:6.0f} ms, "
                f"ratio {row['ratio_cycles_over_svdist']:.1f}; distance rel. median {agree['distance_rel_median']:.2e} "
                f"p99 {agree['distance_rel_p99']:.2e}; ids differ {agree['identity_disagree_pct']:.2f} %; "
                f"reprojection median {agree['reprojection_px_median']:.3f} px p99 {agree['reprojection_px_p99']:.3f} px",
                flush=True,
            )

    colour = None
    if args.rgb_samples > 0:
        world_node = bpy.data.objects.get("svdist_world")
        matched_shading(dict(world_node.items()) if world_node else {})
        set_camera(cam_data, "osl", lens, view, work)
        scene.cycles.samples = args.rgb_samples
        scene.cycles.filter_width = 1.0
        scene.render.filepath = str(work / "cycles_osl_rgb.exr")
        t0 = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        colour = compare_rgb(work, read_exr(work / "cycles_osl_rgb.exr"), lens)
        colour.update({"cycles_samples": args.rgb_samples, "cycles_ms": 1e3 * (time.perf_counter() - t0)})
        colour["svdist_color_samples"] = view["timings"][0]["color_samples"]
        print(
            f"colour against Cycles' {args.rgb_samples}-sample reference: PSNR {colour['psnr_db']:.2f} dB "
            f"(id edges {colour['psnr_edges_db']:.2f} dB over {colour['edge_pixels']} pixels, "
            f"elsewhere {colour['psnr_interior_db']:.2f} dB), mean |difference| {colour['mean_abs']:.2f} of 255",
            flush=True,
        )

    report = {
        "benchmark": "blender-cycles",
        "date": time.strftime("%Y-%m-%d"),
        "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip(),
        "blender": bpy.app.version_string,
        "cycles_device": args.device,
        "threads": args.threads,
        "size": args.size,
        "lens": args.lens,
        "scene": view["scene"],
        "svdist": {"adapter": view["adapter"], "settings": view["settings"], "timings": view["timings"]},
        "cycles_settings": {
            "denoising": False,
            "adaptive_sampling": False,
            "pixel_filter": "box, 0.01 px",
            "persistent_data": True,
            "max_bounces": scene.cycles.max_bounces,
        },
        "import_glb_s": import_s,
        "results": rows,
        "colour": colour,
    }
    out = ROOT / args.out
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2))

    print()
    print("| camera | spp | Cycles ms | svdist ms | Cycles/svdist | dist. rel. median | dist. rel. p99 | ids differ | reproj. p99 px |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        a = r["agreement"]
        print(
            f"| {r['camera']} | {r['samples']} | {r['cycles_median_ms']:.0f} | {r['svdist_median_ms']:.0f} | "
            f"{r['ratio_cycles_over_svdist']:.1f} | {a['distance_rel_median']:.1e} | {a['distance_rel_p99']:.1e} | "
            f"{a['identity_disagree_pct']:.2f} % | {a['reprojection_px_p99']:.2f} |"
        )
    print(f"written to {out}")


if __name__ == "__main__":
    sys.exit(main())
