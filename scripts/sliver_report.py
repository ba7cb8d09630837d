#!/usr/bin/python3
"""Where the new slivers of a repaired RVE lie (issue 5's 5-degree target).

Reads a repaired RVE (HDF5 layout 2, `rverepair repair -o OUT.h5`) and its
input (an HDF5 RVE as `rverepair generate` writes it), finds every output
triangle whose smallest angle is under --angle degrees while its parent input
triangle's is not, and sorts them by how they meet the intersection curves
(the constraint chains of /constraints): their smallest angle between two
curve edges (the curve's own turn), all three corners on curves, one curve
edge with the small angle at the free corner or at a curve vertex (a fan from
an input vertex to a run of curve points, or a cap), or no curve edge.

  scripts/sliver_report.py OUT.h5 INPUT.h5 [--angle 5]

Needs Debian's python3-h5py (and numpy, which it pulls in).
"""
import argparse
import collections

import h5py
import numpy as np


def angles_deg(a, b, c):
    """The three angles (at a, b, c) of every triangle, in degrees."""
    def at(p, q, r):
        u, v = q - p, r - p
        return np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), (u * v).sum(-1)))
    return np.stack([at(a, b, c), at(b, c, a), at(c, a, b)], -1)


def curve_features(out):
    """Per tow name: the set of curve edges (u, v), u < v, and of curve vertices."""
    edges, verts = collections.defaultdict(set), collections.defaultdict(set)
    for name, c in out['constraints'].items():
        tow_a, tow_b = name.split('_')
        closed = c['chain_closed'][:]
        for side, tow in (('a', tow_a), ('b', tow_b)):
            chain, off = c['chain_' + side][:], c['chain_offsets_' + side][:]
            for k in range(len(off) - 1):
                run = chain[off[k]:off[k + 1]].tolist()
                pairs = list(zip(run, run[1:])) + ([(run[-1], run[0])] if closed[k] and len(run) > 2 else [])
                edges[tow].update((min(p, q), max(p, q)) for p, q in pairs)
                verts[tow].update(run)
    return edges, verts


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('output')
    ap.add_argument('input')
    ap.add_argument('--angle', type=float, default=5.0)
    a = ap.parse_args()
    out, inp = h5py.File(a.output, 'r'), h5py.File(a.input, 'r')
    edges, verts = curve_features(out)
    kinds = collections.Counter()
    total = 0
    for name, g in out['tows'].items():
        v, t, parent = g['vertices'][:], g['triangles'][:], g['parent_triangle'][:]
        vi, ti = inp['tows'][name]['vertices'][:], inp['tows'][name]['triangles'][:]
        ang = angles_deg(v[t[:, 0]], v[t[:, 1]], v[t[:, 2]])
        ang_in = angles_deg(vi[ti[:, 0]], vi[ti[:, 1]], vi[ti[:, 2]]).min(1)
        ce, cv = edges[name], verts[name]
        for f in np.where((ang.min(1) < a.angle) & (ang_in[parent] >= a.angle))[0]:
            total += 1
            tri = t[f].tolist()
            k = int(np.argmin(ang[f]))
            apex, p, q = tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]
            on_curve = [(min(x, y), max(x, y)) in ce for x, y in ((apex, p), (p, q), (q, apex))]
            if on_curve[0] and on_curve[2]:
                kinds['small angle between two curve edges (the curve turns)'] += 1
            elif all(x in cv for x in tri):
                kinds['all three corners on curves'] += 1
            elif any(on_curve):
                where = 'the free corner' if apex not in cv else 'a curve vertex'
                free = [x for x in tri if x not in cv]
                origin = 'an input vertex' if free and free[0] < len(vi) else 'a new vertex'
                shape = 'cap' if ang[f].max() > 150 else 'needle'
                kinds[f'one curve edge, small angle at {where}, {shape}, free corner {origin}'] += 1
            else:
                kinds['no curve edge'] += 1
    print(f'{total} output triangles under {a.angle:g} degrees whose input triangle is not')
    for kind, n in kinds.most_common():
        print(f'{n:8d}  {kind}')


if __name__ == '__main__':
    main()
