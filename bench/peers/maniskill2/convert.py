"""`gsl env export` folders -> what ManiSkill2 0.5.3's TurnFaucet-v0 loads (docs/fidelity.md).

Usage: convert.py EXPORT_DIR OUT_DIR

Per faucet: OUT/<id>/mobility_cvx.urdf and OUT/models.json (scale 1: gsl's faucets already have
their size; offset 0: ManiSkill2 puts the bottom 1 cm above the ground itself; the switch links
from semantics.txt). Two changes to the URDF, both so that SAPIEN simulates what gsl simulates:
  * a fixed root joint turning the faucet by -pi/2 about z: gsl's generator builds faucets facing
    -y and turns them to face the robot (`object_yaw`); ManiSkill2 applies only its yaw noise;
  * every <cylinder> collider written as a 32-sided convex prism: SAPIEN turns cylinder colliders
    into capsules, rapier (and the faucet gsl exports) keeps them cylinders.
"""
import json
import math
import os
import re
import sys

SIDES = 32


def prism_obj(radius, length):
    """A closed convex prism along z, centred on the origin, as OBJ text."""
    ring = [(radius * math.cos(2 * math.pi * i / SIDES), radius * math.sin(2 * math.pi * i / SIDES)) for i in range(SIDES)]
    verts = [f"v {x:.7f} {y:.7f} {z:.7f}" for z in (-length / 2, length / 2) for x, y in ring]
    bottom = "f " + " ".join(str(SIDES - i) for i in range(SIDES))  # facing -z
    top = "f " + " ".join(str(SIDES + 1 + i) for i in range(SIDES))  # facing +z
    sides = [f"f {i + 1} {(i + 1) % SIDES + 1} {SIDES + (i + 1) % SIDES + 1} {SIDES + i + 1}" for i in range(SIDES)]
    return "o prism\n" + "\n".join(verts + [bottom, top] + sides) + "\n"


def convert(src, dst, model_id):
    folder, out = os.path.join(src, model_id), os.path.join(dst, model_id)
    os.makedirs(os.path.join(out, "prisms"), exist_ok=True)
    urdf = open(os.path.join(folder, "mobility.urdf")).read()
    root = re.search(r'<link name="([^"]+)"', urdf).group(1)
    turn = ('<link name="gsl_world"/>\n  <joint name="gsl_object_yaw" type="fixed">'
            '<origin xyz="0 0 0" rpy="0 0 -1.5707963267948966"/>'
            f'<parent link="gsl_world"/><child link="{root}"/></joint>\n  ')
    urdf = urdf.replace(f'<link name="{root}">', turn + f'<link name="{root}">', 1)

    def prism(match):
        radius, length = float(match.group(1)), float(match.group(2))
        name = f"prisms/r{radius:.6f}_l{length:.6f}.obj"
        with open(os.path.join(out, name), "w") as f:
            f.write(prism_obj(radius, length))
        return f'<mesh filename="{name}"/>'

    urdf = re.sub(r'<cylinder radius="([^"]+)" length="([^"]+)"\s*/>', prism, urdf)
    meshes = os.path.join(out, "textured_objs")
    if not os.path.exists(meshes):
        os.symlink(os.path.abspath(os.path.join(folder, "textured_objs")), meshes)
    with open(os.path.join(out, "mobility_cvx.urdf"), "w") as f:
        f.write(urdf)
    semantics = [line.split() for line in open(os.path.join(folder, "semantics.txt")) if line.strip()]
    return {"scale": 1.0, "offset": [0.0, 0.0, 0.0], "semantics": [s[:3] for s in semantics],
            # Only read when no scale is given; written for completeness.
            "bbox": {"min": [-0.15, -0.15, 0.0], "max": [0.15, 0.15, 0.3]}}


def main():
    src, dst = sys.argv[1], sys.argv[2]
    os.makedirs(dst, exist_ok=True)
    models = {m: convert(src, dst, m) for m in sorted(os.listdir(src)) if os.path.isdir(os.path.join(src, m))}
    with open(os.path.join(dst, "models.json"), "w") as f:
        json.dump(models, f, indent=1)
    print(f"{len(models)} faucets converted into {dst}")


if __name__ == "__main__":
    main()
