"""Import before mani_skill2: runs ManiSkill2 0.5.3 without SAPIEN's renderer.

SAPIEN 2.2.2's renderer needs a Vulkan device with VK_KHR_external_semaphore_fd, which a machine
without a GPU does not have (Mesa's lavapipe lacks it). With obs_mode="state" nothing is drawn, so
the renderer, cameras, lights and visual shapes are skipped; physics is untouched.
"""
import sapien.core as sapien
from mani_skill2.envs import sapien_env


class _NoRenderer:
    def __init__(self, *args, **kwargs):
        pass

    def set_log_level(self, *args, **kwargs):
        pass

    def create_material(self, *args, **kwargs):
        return _Nothing()


class _Nothing:
    def __getattr__(self, name):
        return lambda *args, **kwargs: None


sapien.SapienRenderer = _NoRenderer
_set_renderer = sapien.Engine.set_renderer
sapien.Engine.set_renderer = lambda self, r: None if isinstance(r, _NoRenderer) else _set_renderer(self, r)
_add_ground = sapien_env.BaseEnv._add_ground
sapien_env.BaseEnv._add_ground = lambda self, altitude=0.0, render=True: _add_ground(self, altitude, render=False)
sapien_env.BaseEnv._setup_cameras = lambda self: None
sapien_env.BaseEnv._setup_lighting = lambda self: None
sapien_env.BaseEnv.update_render = lambda self: None
for _cls in [sapien.ActorBuilder] + ([sapien.LinkBuilder] if hasattr(sapien, "LinkBuilder") else []):
    for _name in ("add_box_visual", "add_sphere_visual", "add_capsule_visual", "add_visual_from_file",
                  "add_visual_from_mesh", "add_plane_visual"):
        if hasattr(_cls, _name):
            setattr(_cls, _name, lambda self, *args, **kwargs: None)
