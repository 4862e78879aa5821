"""What the panorama costs per semantic class: CPU ms per six-view panorama with only the ego plus one
class drawn, then everything (town scenery only, no traffic), one core.

    MUJOCO_GL=egl LP_NUM_THREADS=0 python benchmarks/render_layers.py [--town town02]
"""

from __future__ import annotations

import argparse
import json

import mujoco
import numpy as np

from covlm_mj.bench.render import measure, poses
from covlm_mj.semantics import SemanticClass
from covlm_mj.sensors import CameraRigConfig, SegmentationRenderer, add_camera_rig
from covlm_mj.sim.world import World
from covlm_mj.towns.registry import load_town

HIDDEN_GROUP = 4  # not drawn by the renderer (it draws groups 0-2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--town", default="town02")
    args = parser.parse_args()
    world = World(load_town(args.town), extensions=[add_camera_rig(CameraRigConfig())])
    model = world.model
    cls, drawn = model.geom_user[:, 0].astype(int), model.geom_group.copy()
    pose_list = poses(world, 6, 0)
    ego = cls == SemanticClass.EGO
    masks = {"ego": ego}
    for c in sorted({int(c) for c in cls[(drawn < 3) & ~ego]}):
        masks[f"ego+{SemanticClass(c).name}"] = ego | (cls == c)
    masks["all"] = np.ones(model.ngeom, bool)
    for label, mask in masks.items():
        model.geom_group[:] = drawn
        model.geom_group[(drawn < 3) & ~mask] = HIDDEN_GROUP
        meshes = [
            g for g in np.flatnonzero(mask & (drawn < 3)) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
        ]
        faces = int(sum(model.mesh_facenum[model.geom_dataid[g]] for g in meshes))
        renderer = SegmentationRenderer(model, CameraRigConfig())
        result = measure(renderer.render, world, pose_list, 15, 3)
        renderer.close()
        print(
            json.dumps(
                {"drawn": label, "triangles": faces, "cpu_ms_per_panorama": result["cpu_ms_per_panorama"]}
            )
        )


if __name__ == "__main__":
    main()
