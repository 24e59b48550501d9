#!/usr/bin/python3
"""Generates keyhole's stylised meshes as OBJ files (metres, with per-vertex normals).

Each mesh lies in the modified-DH frame of its link:
the renderer places it with that frame's pose and nothing else. Standard library
only, deterministic output: run `/usr/bin/python3 assets/generate_assets.py` from
anywhere and it rewrites the files beside this script.
"""

import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


class Mesh:
    """Triangles with per-vertex normals; shapes are appended in place."""

    def __init__(self):
        self.v = []  # (x, y, z)
        self.n = []  # unit normals, one per vertex
        self.f = []  # (i, j, k), counter-clockwise seen from outside

    def vertex(self, p, n):
        length = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2) or 1.0
        self.v.append(tuple(p))
        self.n.append((n[0] / length, n[1] / length, n[2] / length))
        return len(self.v) - 1

    def tri(self, a, b, c):
        self.f.append((a, b, c))

    def quad(self, a, b, c, d):
        self.tri(a, b, c)
        self.tri(a, c, d)


# --- small vector helpers -------------------------------------------------------

def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def basis(axis):
    """Two unit vectors u, w with (u, w, axis) right-handed."""
    ax = {'x': (1, 0, 0), 'y': (0, 1, 0), 'z': (0, 0, 1)}.get(axis, axis)
    ref = (0, 0, 1) if abs(ax[2]) < 0.9 else (1, 0, 0)
    u = cross(ref, ax)
    lu = math.sqrt(sum(c * c for c in u))
    u = scale(u, 1 / lu)
    w = cross(ax, u)
    return ax, u, w


def frame_point(centre, axis_vecs, s, r_u, r_w):
    ax, u, w = axis_vecs
    return add(centre, add(scale(ax, s), add(scale(u, r_u), scale(w, r_w))))


# --- shapes ------------------------------------------------------------------------

def profile(m, centre, axis, pts, seg, cap0=True, cap1=True):
    """A solid of revolution about `axis` through `centre`: pts = [(s, r), ...] along
    the axis (s increasing). Side normals from the profile slope; flat end caps."""
    vecs = basis(axis)
    ax = vecs[0]
    rings = []
    for k, (s, r) in enumerate(pts):
        # profile tangent by central difference gives the normal's axial part
        s0, r0 = pts[max(k - 1, 0)]
        s1, r1 = pts[min(k + 1, len(pts) - 1)]
        ds, dr = s1 - s0, r1 - r0
        ring = []
        for j in range(seg):
            t = 2 * math.pi * j / seg
            cu, cw = math.cos(t), math.sin(t)
            p = frame_point(centre, vecs, s, r * cu, r * cw)
            radial = add(scale(vecs[1], cu), scale(vecs[2], cw))
            n = add(scale(radial, ds), scale(ax, -dr))
            ring.append(m.vertex(p, n))
        rings.append(ring)
    for a, b in zip(rings, rings[1:]):
        for j in range(seg):
            j1 = (j + 1) % seg
            m.quad(a[j], a[j1], b[j1], b[j])
    for end, (s, r), sign in ((cap0, pts[0], -1), (cap1, pts[-1], 1)):
        if not end or r <= 1e-9:
            continue
        c = m.vertex(frame_point(centre, vecs, s, 0, 0), scale(ax, sign))
        ring = [m.vertex(frame_point(centre, vecs, s, r * math.cos(2 * math.pi * j / seg),
                                     r * math.sin(2 * math.pi * j / seg)), scale(ax, sign))
                for j in range(seg)]
        for j in range(seg):
            j1 = (j + 1) % seg
            if sign > 0:
                m.tri(c, ring[j], ring[j1])
            else:
                m.tri(c, ring[j1], ring[j])


def cylinder(m, centre, axis, s0, s1, r, seg=20):
    profile(m, centre, axis, [(s0, r), (s1, r)], seg)


def tube(m, centre, axis, s0, s1, r_in, r_out, seg=24):
    """A hollow cylinder (bearing, collar): outer and inner walls plus annular ends."""
    vecs = basis(axis)
    ax = vecs[0]

    def ring(s, r, n_of):
        out = []
        for j in range(seg):
            t = 2 * math.pi * j / seg
            cu, cw = math.cos(t), math.sin(t)
            radial = add(scale(vecs[1], cu), scale(vecs[2], cw))
            out.append(m.vertex(frame_point(centre, vecs, s, r * cu, r * cw), n_of(radial)))
        return out

    o0 = ring(s0, r_out, lambda rd: rd)
    o1 = ring(s1, r_out, lambda rd: rd)
    i0 = ring(s0, r_in, lambda rd: scale(rd, -1))
    i1 = ring(s1, r_in, lambda rd: scale(rd, -1))
    e0o = ring(s0, r_out, lambda rd: scale(ax, -1))
    e0i = ring(s0, r_in, lambda rd: scale(ax, -1))
    e1o = ring(s1, r_out, lambda rd: ax)
    e1i = ring(s1, r_in, lambda rd: ax)
    for j in range(seg):
        j1 = (j + 1) % seg
        m.quad(o0[j], o0[j1], o1[j1], o1[j])
        m.quad(i0[j], i1[j], i1[j1], i0[j1])
        m.quad(e1o[j], e1o[j1], e1i[j1], e1i[j])
        m.quad(e0o[j], e0i[j], e0i[j1], e0o[j1])


def torus(m, centre, axis, major_u, major_w, minor, seg=32, side=10):
    """A ring in the plane across `axis`; elliptical when major_u != major_w."""
    vecs = basis(axis)
    ax, u, w = vecs
    idx = []
    for i in range(seg):
        t = 2 * math.pi * i / seg
        c = frame_point(centre, vecs, 0, major_u * math.cos(t), major_w * math.sin(t))
        # outward direction of the centre line (normal of the ellipse in its plane)
        out = add(scale(u, major_w * math.cos(t)), scale(w, major_u * math.sin(t)))
        lo = math.sqrt(sum(x * x for x in out))
        out = scale(out, 1 / lo)
        row = []
        for k in range(side):
            p = 2 * math.pi * k / side
            n = add(scale(out, math.cos(p)), scale(ax, math.sin(p)))
            row.append(m.vertex(add(c, scale(n, minor)), n))
        idx.append(row)
    for i in range(seg):
        i1 = (i + 1) % seg
        for k in range(side):
            k1 = (k + 1) % side
            m.quad(idx[i][k], idx[i1][k], idx[i1][k1], idx[i][k1])


def box(m, lo, hi):
    """An axis-aligned box with sharp edges (4 vertices per face)."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    faces = [
        ((1, 0, 0), [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)]),
        ((-1, 0, 0), [(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)]),
        ((0, 1, 0), [(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)]),
        ((0, -1, 0), [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)]),
        ((0, 0, 1), [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]),
        ((0, 0, -1), [(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)]),
    ]
    for n, ps in faces:
        ids = [m.vertex(p, n) for p in ps]
        m.quad(*ids)


def hemisphere_pts(s_base, r, n=6):
    """Profile points of a dome of radius r from s_base (r) to s_base + r (0)."""
    return [(s_base + r * math.sin(math.pi / 2 * k / n), r * math.cos(math.pi / 2 * k / n))
            for k in range(n + 1)]


# --- the meshes --------------------------------------------------------------------

def link1():
    # shoulder housing turning about z1, and the boss of joint 2 (axis z2 = -y1)
    m = Mesh()
    profile(m, (0, 0, 0), 'z', [(-0.16, 0.07), (-0.15, 0.07), (-0.14, 0.055),
                               (0.04, 0.055), (0.05, 0.045)], 28)
    cylinder(m, (0, 0, 0), 'y', -0.075, 0.075, 0.042, 24)
    return m


def link2():
    # upper arm along +x2 from joint 2 (origin) to joint 3 (x2 = 0.25), hubs about z
    m = Mesh()
    box(m, (0.0, -0.02, -0.018), (0.25, 0.02, 0.018))
    cylinder(m, (0, 0, 0), 'z', -0.03, 0.03, 0.035, 24)
    cylinder(m, (0.25, 0, 0), 'z', -0.03, 0.03, 0.032, 24)
    return m


def link3():
    # forearm along -y3 from the elbow to the wrist flange; W (y3 = -0.30) is the
    # gimbal's centre, so the tube stops where link 4's ring begins
    m = Mesh()
    cylinder(m, (0, 0, 0), 'z', -0.028, 0.028, 0.03, 16)
    shaft = [(0.04 * k, 0.02) for k in range(5)]
    profile(m, (0, 0, 0), (0, -1, 0), shaft + [(0.18, 0.02), (0.19, 0.03), (0.205, 0.03)], 20)
    return m


def link4():
    # outer gimbal ring in the plane of z4 and z5 (axis x4), with the stem to the
    # forearm flange along -z4
    m = Mesh()
    torus(m, (0, 0, 0), 'x', 0.075, 0.075, 0.007, 40, 8)
    cylinder(m, (0, 0, 0), 'z', -0.095, -0.075, 0.012, 16)
    return m


def link5():
    # inner gimbal ring in the plane of z5 and z6 = y5 (axis x5), with the pins along
    # z5 that carry it in the outer ring
    m = Mesh()
    torus(m, (0, 0, 0), 'x', 0.058, 0.058, 0.006, 36, 8)
    cylinder(m, (0, 0, 0), 'z', 0.058, 0.078, 0.005, 12)
    cylinder(m, (0, 0, 0), 'z', -0.078, -0.058, 0.005, 12)
    return m


def link6():
    # the probe clamp: a sleeve along z6 through the inner ring's bearings
    m = Mesh()
    tube(m, (0, 0, 0), 'z', -0.064, 0.064, 0.0105, 0.016, 24)
    tube(m, (0, 0, 0), 'z', -0.02, 0.02, 0.016, 0.024, 24)
    return m


def probe():
    # ultrasound probe along +z from W (0) to the tip (0.30 m): a 10 mm shaft and a
    # wider, rounded transducer head ending exactly at the tip
    m = Mesh()
    head_r = 0.016
    pts = [(0.0, 0.010), (0.24, 0.010), (0.255, head_r), (0.30 - head_r, head_r)]
    pts += hemisphere_pts(0.30 - head_r, head_r, 6)[1:]
    profile(m, (0, 0, 0), 'z', pts, 24)
    return m


def block():
    # a unit cube centred on the origin: the renderer scales and places one per jaw
    # block and foam band, sized from the scene's channel
    m = Mesh()
    box(m, (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    return m


def pelvis():
    # a stylised pelvic ring around a channel along +y, about 0.25 m wide, with two
    # iliac wings flaring up and out
    m = Mesh()
    torus(m, (0, 0, 0), 'y', 0.105, 0.075, 0.02, 32, 8)
    for s in (-1, 1):
        torus(m, (s * 0.09, 0.015, 0.06), (s * 0.5, 0.2, 1.0), 0.03, 0.045, 0.012, 20, 8)
    return m


def write_obj(path, m, title):
    lines = ['# keyhole: %s (generated by assets/generate_assets.py; metres)' % title,
             '# %d vertices, %d triangles' % (len(m.v), len(m.f))]
    lines += ['v %.5g %.5g %.5g' % tuple(0.0 if abs(c) < 5e-7 else c for c in p) for p in m.v]
    lines += ['vn %.4g %.4g %.4g' % tuple(0.0 if abs(c) < 5e-5 else c for c in n) for n in m.n]
    lines += ['f %d//%d %d//%d %d//%d' % (a + 1, a + 1, b + 1, b + 1, c + 1, c + 1)
              for a, b, c in m.f]
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, 'w', newline='\n') as out:
        out.write('\n'.join(lines) + '\n')


def main():
    meshes = [
        ('apollo/link1.obj', link1, 'Apollo link 1, shoulder housing, DH frame 1'),
        ('apollo/link2.obj', link2, 'Apollo link 2, upper arm along +x2, DH frame 2'),
        ('apollo/link3.obj', link3, 'Apollo link 3, forearm along -y3, DH frame 3'),
        ('apollo/link4.obj', link4, 'Apollo link 4, outer gimbal ring, DH frame 4'),
        ('apollo/link5.obj', link5, 'Apollo link 5, inner gimbal ring, DH frame 5'),
        ('apollo/link6.obj', link6, 'Apollo link 6, probe clamp, DH frame 6'),
        ('instrument/probe.obj', probe, 'ultrasound probe along +z, W at 0, tip at 0.30'),
        ('orifice/block.obj', block, 'unit cube centred on the origin (foam jaw blocks and bands)'),
        ('orifice/pelvis.obj', pelvis, 'stylised pelvis, channel along +y'),
    ]
    for rel, make, title in meshes:
        m = make()
        write_obj(os.path.join(HERE, rel), m, title)
        print('%-22s %5d vertices %5d triangles' % (rel, len(m.v), len(m.f)))


if __name__ == '__main__':
    main()
