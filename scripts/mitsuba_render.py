#!/usr/bin/env python3
"""Renders the scene `plume bench mitsuba` exported (scene.json + density.vol) with Mitsuba 3
(variant scalar_rgb, integrator volpath) and prints its cost as JSON.

Only the benchmark uses this; the test suite never needs Mitsuba. Usage:
    mitsuba_render.py SCENE.json OUT.exr --spp N --seed S
"""
import argparse
import json
import time

import mitsuba as mi

mi.set_variant("scalar_rgb")
from mitsuba import ScalarTransform4f as T  # noqa: E402


def scene_dict(s, spp, seed):
    grid_to_world = T(s["grid_to_world"])
    return {
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": s["max_depth"]},
        "sensor": {
            "type": "perspective",
            "fov": s["fov"],
            "fov_axis": "y",
            "to_world": T().look_at(origin=s["eye"], target=s["look_at"], up=s["up"]),
            "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
            "film": {
                "type": "hdrfilm",
                "width": s["width"],
                "height": s["height"],
                "rfilter": {"type": "box"},
                "pixel_format": "rgb",
                "component_format": "float32",
            },
        },
        "sun": {
            "type": "directional",
            "direction": s["sun_direction"],
            "irradiance": {"type": "rgb", "value": s["sun_rgb"]},
        },
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": s["sky_rgb"]}},
        "smoke": {
            "type": "heterogeneous",
            "albedo": s["albedo"],
            "scale": s["sigma_t"],
            "sigma_t": {
                "type": "gridvolume",
                "filename": s["grid"],
                "filter_type": "trilinear",
                "to_world": grid_to_world,
            },
            "phase": {"type": "hg", "g": s["g"]},
        },
        # The medium lives inside the grid's box: a null-BSDF cube over the unit cube.
        "box": {
            "type": "cube",
            "to_world": grid_to_world @ T().translate([0.5, 0.5, 0.5]) @ T().scale(0.5),
            "bsdf": {"type": "null"},
            "interior": {"type": "ref", "id": "smoke"},
        },
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    with open(a.scene) as f:
        s = json.load(f)
    d = scene_dict(s, a.spp, a.seed)
    d["smoke"]["id"] = "smoke"
    scene = mi.load_dict(d)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    img = mi.render(scene, spp=a.spp, seed=a.seed)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    mi.Bitmap(img).write(a.out)
    paths = s["width"] * s["height"] * a.spp
    print(json.dumps({"cpu_seconds": cpu, "seconds": wall, "paths": paths,
                      "paths_per_cpu_second": paths / cpu, "version": mi.__version__}))


if __name__ == "__main__":
    main()
