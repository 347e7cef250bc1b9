# Writes scenes/courtyard/ (scene.gltf, scene.bin, checker.png, leaves.png, spec.json): a small
# open court (metres, glTF axes, +Y up) lit the ways real files are: a sun, a point light and a
# spot light (KHR_lights_punctual), a uniform sky (the spec's `environment`), with a textured
# ground, an alpha-masked double-sided leaf screen, a stone block, a red wall and the file's
# own camera. Python standard library only; the output is committed, so run it only to change
# the scene (then render the Cycles reference again: bench/cycles/render_courtyard.py):
#   python3 bench/cycles/make_courtyard.py scenes/courtyard
import json
import math
import os
import struct
import sys
import zlib

out_dir = sys.argv[1]
os.makedirs(out_dir, exist_ok=True)


def write_png(path, width, height, channels, pixel):
    """8-bit PNG; pixel(x, y) returns `channels` bytes-valued ints, y = 0 the top row."""
    raw = bytearray()
    for y in range(height):
        raw.append(0)  # no filter
        for x in range(width):
            raw.extend(pixel(x, y))
    color_type = {3: 2, 4: 6}[channels]

    def chunk(tag, data):
        body = tag + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n"
    png += chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, color_type, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(bytes(raw), 9))
    png += chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


# Ground: 8 x 8 checks of two sRGB colours, 8 texels each.
def checker(x, y):
    return (200, 190, 160) if ((x // 8) + (y // 8)) % 2 == 0 else (95, 110, 125)


write_png(os.path.join(out_dir, "checker.png"), 64, 64, 3, checker)


# Leaves: green (varying by row and column), alpha 0 in a lattice of round holes (radius 0.42
# of the 16-texel cell: about 55% leaf); hidden texels keep the leaf's colour.
def leaves(x, y):
    cx, cy = (x % 16) - 7.5, (y % 16) - 7.5
    hole = cx * cx + cy * cy < (0.42 * 16) ** 2
    g = 120 + (x * 7 + y * 3) % 60
    return (60 + (x * 5) % 40, g, 40, 0 if hole else 255)


write_png(os.path.join(out_dir, "leaves.png"), 64, 64, 4, leaves)

# Geometry: each mesh is a list of quads (4 corners counter-clockwise seen from the front,
# normal, uv at the corners).
meshes = []  # (name, material index, quads)


def box(cx, cy, cz, sx, sy, sz):
    hx, hy, hz = sx / 2, sy / 2, sz / 2
    quads = []
    faces = [((1, 0, 0), (0, 0, -1), (0, 1, 0)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
             ((0, 1, 0), (1, 0, 0), (0, 0, -1)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
             ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (-1, 0, 0), (0, 1, 0))]
    for n, u, v in faces:
        c = [cx + n[0] * hx, cy + n[1] * hy, cz + n[2] * hz]
        eu = [u[0] * hx, u[1] * hy, u[2] * hz]
        ev = [v[0] * hx, v[1] * hy, v[2] * hz]
        corners = []
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            corners.append([c[i] + su * eu[i] + sv * ev[i] for i in range(3)])
        quads.append((corners, n, [(0, 1), (1, 1), (1, 0), (0, 0)]))
    return quads


ground = [([[-3, 0, 3], [3, 0, 3], [3, 0, -3], [-3, 0, -3]], (0, 1, 0), [(0, 1), (1, 1), (1, 0), (0, 0)])]
screen = [([[1.3, 0.15, 0.6], [1.3, 0.15, -1.6], [1.3, 1.75, -1.6], [1.3, 1.75, 0.6]], (1, 0, 0),
           [(0, 1), (1.375, 1), (1.375, 0), (0, 0)])]
meshes.append(("ground", 0, ground))
meshes.append(("stone_block", 1, box(-1.2, 0.5, 0.3, 1.0, 1.0, 1.0)))
meshes.append(("wall", 2, box(-0.5, 0.9, -2.2, 4.0, 1.8, 0.3)))
meshes.append(("leaf_screen", 3, screen))

binary = bytearray()
buffer_views, accessors, gltf_meshes = [], [], []


def add_view(data, target):
    while len(binary) % 4:
        binary.append(0)
    buffer_views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(data), "target": target})
    binary.extend(data)
    return len(buffer_views) - 1


for name, material, quads in meshes:
    pos, nor, uv, idx = [], [], [], []
    for corners, n, uvs in quads:
        base = len(pos) // 3
        for c, t in zip(corners, uvs):
            pos += c
            nor += n
            uv += t
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    count = len(pos) // 3
    lo = [min(pos[i::3]) for i in range(3)]
    hi = [max(pos[i::3]) for i in range(3)]
    vp = add_view(struct.pack("<%df" % len(pos), *pos), 34962)
    vn = add_view(struct.pack("<%df" % len(nor), *nor), 34962)
    vt = add_view(struct.pack("<%df" % len(uv), *uv), 34962)
    vi = add_view(struct.pack("<%dH" % len(idx), *idx), 34963)
    first = len(accessors)
    accessors += [
        {"bufferView": vp, "componentType": 5126, "count": count, "type": "VEC3", "min": lo, "max": hi},
        {"bufferView": vn, "componentType": 5126, "count": count, "type": "VEC3"},
        {"bufferView": vt, "componentType": 5126, "count": count, "type": "VEC2"},
        {"bufferView": vi, "componentType": 5123, "count": len(idx), "type": "SCALAR"},
    ]
    gltf_meshes.append({"name": name, "primitives": [{
        "attributes": {"POSITION": first, "NORMAL": first + 1, "TEXCOORD_0": first + 2},
        "indices": first + 3, "material": material}]})


def lambertian(name, factor, texture=None):
    pbr = {"baseColorFactor": factor, "metallicFactor": 0.0, "roughnessFactor": 1.0}
    if texture is not None:
        pbr["baseColorTexture"] = {"index": texture}
    return {"name": name, "pbrMetallicRoughness": pbr,
            "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}}


materials = [
    lambertian("ground", [1, 1, 1, 1], 0),
    lambertian("stone", [0.72, 0.7, 0.66, 1]),
    lambertian("red_brick", [0.6, 0.16, 0.1, 1]),
    dict(lambertian("leaves", [1, 1, 1, 1], 1), alphaMode="MASK", alphaCutoff=0.5, doubleSided=True),
]


def normalize(v):
    n = math.sqrt(sum(c * c for c in v))
    return [c / n for c in v]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def quaternion(m):
    """(x, y, z, w) of the rotation whose matrix has columns m[0], m[1], m[2]."""
    (m00, m10, m20), (m01, m11, m21), (m02, m12, m22) = m
    t = m00 + m11 + m22
    if t > 0:
        s = 2 * math.sqrt(1 + t)
        return [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, s / 4]
    if m00 > m11 and m00 > m22:
        s = 2 * math.sqrt(1 + m00 - m11 - m22)
        return [s / 4, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s]
    if m11 > m22:
        s = 2 * math.sqrt(1 + m11 - m00 - m22)
        return [(m01 + m10) / s, s / 4, (m12 + m21) / s, (m02 - m20) / s]
    s = 2 * math.sqrt(1 + m22 - m00 - m11)
    return [(m02 + m20) / s, (m12 + m21) / s, s / 4, (m10 - m01) / s]


def aim(direction, up=(0, 1, 0)):
    """The rotation taking -Z to `direction` (and +Y towards `up`)."""
    z = normalize([-c for c in direction])
    if abs(sum(a * b for a, b in zip(z, up))) > 0.999:
        up = (1, 0, 0)
    x = normalize(cross(up, z))
    return quaternion([x, cross(z, x), z])


def towards(frm, to):
    return [b - a for a, b in zip(frm, to)]


camera_pos = [4.4, 3.3, 4.2]
spot_pos = [-0.3, 3.0, 0.6]
lights = [
    {"name": "sun", "type": "directional", "color": [1.0, 0.93, 0.8], "intensity": 2.0},
    {"name": "lantern", "type": "point", "color": [1.0, 0.75, 0.45], "intensity": 3.0},
    {"name": "spot", "type": "spot", "color": [0.55, 0.7, 1.0], "intensity": 25.0,
     "spot": {"innerConeAngle": 0.25, "outerConeAngle": 0.35}},
]
nodes = [{"name": n, "mesh": i} for i, n in enumerate(m[0] for m in meshes)]
nodes += [
    {"name": "sun", "rotation": aim([0.5, -0.75, 0.45]), "extensions": {"KHR_lights_punctual": {"light": 0}}},
    {"name": "lantern", "translation": [1.9, 1.1, 1.4], "extensions": {"KHR_lights_punctual": {"light": 1}}},
    {"name": "spot", "translation": spot_pos, "rotation": aim(towards(spot_pos, [-0.6, 0.9, -2.05])),
     "extensions": {"KHR_lights_punctual": {"light": 2}}},
    {"name": "view", "camera": 0, "translation": camera_pos, "rotation": aim(towards(camera_pos, [-0.25, 0.45, -0.7]))},
]

gltf = {
    "asset": {"version": "2.0", "generator": "bench/cycles/make_courtyard.py"},
    "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_specular"],
    "extensions": {"KHR_lights_punctual": {"lights": lights}},
    "scene": 0,
    "scenes": [{"nodes": list(range(len(nodes)))}],
    "nodes": nodes,
    "meshes": gltf_meshes,
    "materials": materials,
    "cameras": [{"name": "view", "type": "perspective",
                 "perspective": {"yfov": 0.62, "aspectRatio": 4 / 3, "znear": 0.05, "zfar": 100}}],
    "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 0}],
    "samplers": [{"magFilter": 9729, "minFilter": 9729, "wrapS": 10497, "wrapT": 10497}],
    "images": [{"uri": "checker.png"}, {"uri": "leaves.png"}],
    "buffers": [{"uri": "scene.bin", "byteLength": len(binary)}],
    "bufferViews": buffer_views,
    "accessors": accessors,
}
with open(os.path.join(out_dir, "scene.bin"), "wb") as f:
    f.write(binary)
with open(os.path.join(out_dir, "scene.gltf"), "w") as f:
    json.dump(gltf, f, indent=1)
    f.write("\n")
# The sky and the image; the bake's texel size suits the 6 m court (150 x 150 ground texels).
spec = {"environment": {"radiance": [0.12, 0.16, 0.25]},
        "image": {"width": 320, "height": 240, "samples_per_pixel": 16},
        "bake": {"texel_size": 0.04, "hemicube_resolution": 32}}
with open(os.path.join(out_dir, "spec.json"), "w") as f:
    json.dump(spec, f, indent=1)
    f.write("\n")
