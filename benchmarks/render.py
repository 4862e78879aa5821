"""Six-view panorama rendering rate: the batched SegmentationRenderer vs six mujoco.Renderer calls.

    MUJOCO_GL=egl LP_NUM_THREADS=0 python benchmarks/render.py [--towns town02 town03] [--repeats 5]
        [--frames 40] [--poses 8] [--zfar 400] [--modes seg seg_nocull seg_vlm rgb separate]

Render alone: scene update + six draws + one readback + class mapping, on poses spread along a random
route (physics is not timed). Prints one JSON header line (machine) and one JSON line per (town, mode):
median panoramas/s over `repeats`, its min/max spread, and CPU ms per panorama (with LP_NUM_THREADS=0 all
llvmpipe work is on the calling thread, so CPU time is the one-core cost even on a busy machine).
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from covlm_mj.bench.render import measure, poses
from covlm_mj.bench.timing import gl_renderer_string, machine_info
from covlm_mj.sensors import CameraRigConfig, SegmentationRenderer, add_camera_rig
from covlm_mj.sim.world import World
from covlm_mj.towns.registry import load_town

VLM = (896, 448)  # 2H x H per view, H = 448


class SeparateRenderers:
    """The baseline: one mujoco.Renderer, six update_scene + render calls, classes mapped per view."""

    def __init__(self, model: mujoco.MjModel, cfg: CameraRigConfig):
        self.renderer = mujoco.Renderer(model, cfg.height, cfg.width)
        self.renderer.enable_segmentation_rendering()
        self.names = cfg.camera_names
        self.geom_class = model.geom_user[:, 0].astype(np.uint8)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        out = []
        for name in self.names:
            self.renderer.update_scene(data, camera=name)
            seg = self.renderer.render()
            is_geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
            out.append(np.where(is_geom, self.geom_class[np.maximum(seg[..., 0], 0)], 0))
        return np.stack(out)

    def close(self) -> None:
        self.renderer.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--towns", nargs="+", default=["town02", "town03"])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--frames", type=int, default=40, help="panoramas per pose per repeat")
    parser.add_argument("--poses", type=int, default=8)
    parser.add_argument("--zfar", type=float, default=CameraRigConfig().zfar, help="far plane m, <=0: model")
    parser.add_argument("--modes", nargs="+", default=["seg", "seg_nocull", "seg_vlm", "rgb", "separate"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    zfar = args.zfar if args.zfar > 0 else None
    cfg = CameraRigConfig(zfar=zfar)
    vlm = CameraRigConfig(width=VLM[0], height=VLM[1], zfar=zfar)
    header = machine_info()
    for town_name in args.towns:
        world = World(load_town(town_name), extensions=[add_camera_rig(cfg)])
        pose_list = poses(world, args.poses, args.seed)
        for mode in args.modes:
            rig = vlm if mode == "seg_vlm" else cfg
            if mode == "separate":
                renderer = SeparateRenderers(world.model, cfg)
                render = renderer.render
            else:
                cull = mode != "seg_nocull"
                renderer = SegmentationRenderer(world.model, rig, rgb=mode == "rgb", cull=cull)
                render = renderer.render_rgb if mode == "rgb" else renderer.render
            if header is not None:
                print("# " + json.dumps({**header, "gl_renderer": gl_renderer_string()}), flush=True)
                header = None
            frames = max(args.frames // 8, 2) if rig is vlm else args.frames
            result = measure(render, world, pose_list, frames, args.repeats)
            line = {"town": town_name, "mode": mode, "view": f"{rig.width}x{rig.height}"}
            line["zfar"] = None if mode == "separate" else zfar  # mujoco.Renderer: the model's far plane
            line |= {"ngeom": int(world.model.ngeom), **result}
            print(json.dumps(line), flush=True)
            renderer.close()


if __name__ == "__main__":
    main()
