#!/usr/bin/env python3
"""Writes the VTK XML test files (tests/io/vtk_xml_test.cpp,
tests/io/malformed_test.cpp) from the format's description, independently of
the C++ reader: the good files here, the bad ones in ../malformed (xml_*).

Every good file holds the same closed surface, a unit cube whose six faces
are quads (points 0-7, faces outward), in one of the encodings VTK and
ParaView write, so the reader must give the same mesh from each:

  ascii.vtp               ascii arrays; an InformationKey inside the Points
                          DataArray (VTK 8+ writes them), PointData,
                          CellData and FieldData blocks to skip
  binary_u32.vtp          inline base64, file version 0.1 (UInt32 headers,
                          no header_type), the header encoded apart from its
                          data as VTK does (padding between the two)
  binary_u64_joined.vtp   inline base64, UInt64 headers, header and data in
                          one base64 stream
  zlib_inline.vtp         inline base64, zlib in blocks of 32 bytes (several
                          blocks, a short last one)
  zlib_appended_raw.vtp   raw appended data, zlib, UInt64 (ParaView's default)
  lz4_appended_raw.vtp    raw appended data, LZ4 (vtkLZ4DataCompressor) in
                          blocks of 40 bytes
  lzma_inline.vtu         UnstructuredGrid, inline base64, LZMA
                          (vtkLZMADataCompressor: an xz stream per block) in
                          blocks of 40 bytes
  appended_base64.vtp     base64 appended data, uncompressed, UInt32
  big_endian.vtp          raw appended data, BigEndian, Float64, Int64
  strips.vtp              the cube as two triangle strips (Strips) plus a
                          Verts and a Lines cell to skip
  two_pieces.vtp          two pieces: the cube and the cube moved by (3,0,0)
  grid_ascii.vtu          UnstructuredGrid, ascii: the faces as quads
  grid_mixed.vtu          UnstructuredGrid, raw appended zlib: two faces as
                          triangles, one as a polygon, one as a pixel, two
                          as quads, and a line and a vertex cell to skip
  seam_pieces.vtp         the cube split into two pieces as a parallel writer
                          leaves it: faces 0-2 in piece 0, faces 3-5 in piece
                          1, each piece with its own copy of the 8 points,
                          and piece 1 with a ghost copy of face 0
                          (vtkGhostType 1 in its CellData)
  lzma_zeros.vtp          699,040 points at the origin (16 MiB of Float64
                          zeros) in one LZMA block of ~2.5 kB (~6,700x: near
                          xz's ceiling, under the reader's 8192x bound) and
                          one triangle
  pcube.pvtp              a parallel PolyData file as ParaView writes one:
                          its pieces in pcube/pcube_0.vtp (faces 0-2) and
                          pcube/pcube_1.vtp (faces 3-5, a ghost copy of face
                          0), each with its own copy of the 8 points, and an
                          empty Piece with no Source
  pcube.pvtu              the same as UnstructuredGrid pieces (pcube/*.vtu,
                          the second LZ4-compressed)
  bad_piece_missing.pvtp  names pcube/none.vtp (line 6)
  bad_piece_twice.pvtp    names pcube/pcube_0.vtp on lines 5 and 7 (the second
                          time as pcube/../pcube/pcube_0.vtp)
  bad_piece_type.pvtp     names pcube/pcube_0.vtu, an UnstructuredGrid
  rve.vtm                 a multiblock file as ParaView writes one: a Block
                          with rve/a.vtp (the cube, named warp_0), an empty
                          DataSet, and a nested Block with rve/b.vtu (the
                          cube moved by (0.5, 0.5, 0.5), named weft_0: the
                          two cross)
  bad_missing.vtm         names rve/none.vtp, which does not exist (line 4)
  bad_image.vtm           names rve/image.vti, no surface (line 3)

Run it from anywhere with Debian's python3 (python3-lz4 for LZ4); it
rewrites the files.
"""
import base64
import lzma
import os
import struct
import zlib

import lz4.block

HERE = os.path.dirname(os.path.abspath(__file__))
BAD = os.path.join(HERE, "..", "malformed")

POINTS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
# Quads, counter-clockwise seen from outside.
QUADS = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]

FMT = {"Int8": "b", "UInt8": "B", "Int32": "i", "UInt32": "I", "Int64": "q", "UInt64": "Q", "Float32": "f", "Float64": "d"}


def raw(values, vtype, big=False):
    return struct.pack((">" if big else "<") + FMT[vtype] * len(values), *values)


def header(words, h64, big=False):
    return struct.pack((">" if big else "<") + ("Q" if h64 else "I") * len(words), *words)


COMPRESSORS = {
    "zlib": ("vtkZLibDataCompressor", zlib.compress),
    # LZ4's block format, no size prefix (LZ4_compress_default)
    "lz4": ("vtkLZ4DataCompressor", lambda b: lz4.block.compress(b, store_size=False)),
    # an xz stream with a CRC32 check (lzma_easy_buffer_encode)
    "lzma": ("vtkLZMADataCompressor", lambda b: lzma.compress(b, format=lzma.FORMAT_XZ, check=lzma.CHECK_CRC32)),
}


def block(data, h64, big=False, compress=False, block_size=32768):
    """An array's bytes as VTK stores them: (header, payload). compress:
    False, True (zlib) or a COMPRESSORS key."""
    if not compress:
        return header([len(data)], h64, big), data
    pack = COMPRESSORS["zlib" if compress is True else compress][1]
    blocks = [data[i:i + block_size] for i in range(0, len(data), block_size)] or []
    packed = [pack(b) for b in blocks]
    last = len(blocks[-1]) if blocks else 0
    words = [len(blocks), block_size, last] + [len(p) for p in packed]
    return header(words, h64, big), b"".join(packed)


def b64(x):
    return base64.b64encode(x).decode()


class Doc:
    def __init__(self, kind, version="1.0", h64=True, big=False, compress=False, header_attr=True,
                 block_size=32768):
        self.kind, self.version, self.h64, self.big = kind, version, h64, big
        self.compress, self.header_attr, self.block_size = compress, header_attr, block_size
        self.appended = b""

    def open_tag(self):
        a = f'<VTKFile type="{self.kind}" version="{self.version}" byte_order="{"BigEndian" if self.big else "LittleEndian"}"'
        if self.header_attr:
            a += f' header_type="{"UInt64" if self.h64 else "UInt32"}"'
        if self.compress:
            a += f' compressor="{COMPRESSORS["zlib" if self.compress is True else self.compress][0]}"'
        return a + ">"

    def array(self, values, vtype, name, fmt, comps=1, joined=False, appended_b64=False, extra=""):
        attrs = f'type="{vtype}" Name="{name}"' + (f' NumberOfComponents="{comps}"' if comps > 1 else "")
        if fmt == "ascii":
            text = " ".join(repr(v) if isinstance(v, float) else str(v) for v in values)
            return f'<DataArray {attrs} format="ascii">{extra}\n{text}\n</DataArray>'
        h, p = block(raw(values, vtype, self.big), self.h64, self.big, self.compress, self.block_size)
        if fmt == "binary":
            text = b64(h + p) if joined else b64(h) + b64(p)
            return f'<DataArray {attrs} format="binary">\n{text}\n</DataArray>'
        offset = len(self.appended)
        self.appended += (b64(h) + b64(p)).encode() if appended_b64 else h + p
        return f'<DataArray {attrs} format="appended" offset="{offset}"/>'

    def finish(self, body, appended_encoding=None):
        out = b'<?xml version="1.0"?>\n' + self.open_tag().encode() + b"\n" + body.encode() + b"\n"
        if appended_encoding:
            out += f'<AppendedData encoding="{appended_encoding}">\n   _'.encode() + self.appended + b"\n</AppendedData>\n"
        return out + b"</VTKFile>\n"


def flat_points(pts, shift=0.0):
    return [float(c) + (shift if k == 0 else 0.0) for p in pts for k, c in enumerate(p)]


def polys_arrays(doc, fmt, ptype="Float32", itype="Int32", **kw):
    conn = [i for q in QUADS for i in q]
    offs = [4 * (k + 1) for k in range(len(QUADS))]
    pts = doc.array(flat_points(POINTS), ptype, "Points", fmt, 3, **kw)
    return (f'<Points>{pts}</Points>\n<Polys>{doc.array(conn, itype, "connectivity", fmt, **kw)}\n'
            f'{doc.array(offs, itype, "offsets", fmt, **kw)}</Polys>')


def grid_cube(doc, fmt, itype, pts=None):
    """The cube as an UnstructuredGrid of six quads (VTK type 9), Float64 points."""
    conn = [i for q in QUADS for i in q]
    offs = [4 * (k + 1) for k in range(len(QUADS))]
    pts = flat_points(POINTS) if pts is None else pts
    return (f'<UnstructuredGrid><Piece NumberOfPoints="8" NumberOfCells="6">\n'
            f'<Points>{doc.array(pts, "Float64", "Points", fmt, 3)}</Points>\n'
            f'<Cells>{doc.array(conn, itype, "connectivity", fmt)}{doc.array(offs, itype, "offsets", fmt)}'
            f'{doc.array([9] * 6, "UInt8", "types", fmt)}</Cells>\n</Piece></UnstructuredGrid>')


def piece(inner, n_points=8, polys=6, strips=0, verts=0, lines=0):
    return (f'<PolyData><Piece NumberOfPoints="{n_points}" NumberOfVerts="{verts}" NumberOfLines="{lines}" '
            f'NumberOfStrips="{strips}" NumberOfPolys="{polys}">\n{inner}\n</Piece></PolyData>')


def write(name, data, bad=False):
    with open(os.path.join(BAD if bad else HERE, name), "wb") as f:
        f.write(data)


def good():
    # ascii, with blocks to skip and an InformationKey inside the Points array.
    d = Doc("PolyData")
    info = ('<InformationKey name="L2_NORM_RANGE" location="vtkDataArray" length="2">'
            '<Value index="0">\n0\n</Value><Value index="1">\n1.7320508075688772\n</Value></InformationKey>')
    pts = d.array(flat_points(POINTS), "Float32", "Points", "ascii", 3, extra=info)
    conn = d.array([i for q in QUADS for i in q], "Int64", "connectivity", "ascii")
    offs = d.array([4 * (k + 1) for k in range(6)], "Int64", "offsets", "ascii")
    body = ('<PolyData>\n<FieldData><DataArray type="Int32" Name="TimeStep" NumberOfTuples="1" format="ascii">7'
            '</DataArray></FieldData>\n<Piece NumberOfPoints="8" NumberOfVerts="0" NumberOfLines="0" '
            'NumberOfStrips="0" NumberOfPolys="6">\n<PointData Scalars="s"><DataArray type="Float64" Name="s" '
            'format="ascii">1 2 3 4 5 6 7 8</DataArray></PointData>\n<CellData><DataArray type="Int32" Name="c" '
            f'format="ascii">0 1 2 3 4 5</DataArray></CellData>\n<Points>{pts}</Points>\n<Verts/>\n<Lines/>\n'
            f'<Strips/>\n<Polys>{conn}{offs}</Polys>\n</Piece>\n</PolyData>\n<!-- a comment -->')
    write("ascii.vtp", d.finish(body))

    d = Doc("PolyData", version="0.1", h64=False, header_attr=False)
    write("binary_u32.vtp", d.finish(piece(polys_arrays(d, "binary"))))

    d = Doc("PolyData", h64=True)
    write("binary_u64_joined.vtp", d.finish(piece(polys_arrays(d, "binary", itype="Int64", joined=True))))

    d = Doc("PolyData", h64=False, compress=True, block_size=32)
    write("zlib_inline.vtp", d.finish(piece(polys_arrays(d, "binary", ptype="Float64"))))

    d = Doc("PolyData", h64=True, compress=True)
    write("zlib_appended_raw.vtp", d.finish(piece(polys_arrays(d, "appended", itype="Int64")), "raw"))

    d = Doc("PolyData", h64=True, compress="lz4", block_size=40)
    write("lz4_appended_raw.vtp", d.finish(piece(polys_arrays(d, "appended", itype="Int64")), "raw"))

    d = Doc("UnstructuredGrid", h64=False, compress="lzma", block_size=40)
    write("lzma_inline.vtu", d.finish(grid_cube(d, "binary", "Int32")))

    d = Doc("PolyData", h64=False)
    write("appended_base64.vtp", d.finish(piece(polys_arrays(d, "appended", appended_b64=True)), "base64"))

    d = Doc("PolyData", h64=True, big=True)
    write("big_endian.vtp", d.finish(piece(polys_arrays(d, "appended", ptype="Float64", itype="Int64")), "raw"))

    # Strips: the cube's faces as two strips of 6 triangles each... a strip
    # (0 1 3 2 7 6 4 5 0 1) would need care; two plain strips of 4 points per
    # face pair are used: each quad (a b c d) as the strip a b d c.
    d = Doc("PolyData", h64=True)
    conn, offs = [], []
    for a, b, c, e in QUADS:
        conn += [a, b, e, c]
        offs.append(len(conn))
    pts = d.array(flat_points(POINTS), "Float32", "Points", "appended", 3)
    body = (f'<Points>{pts}</Points>\n<Verts>{d.array([0], "Int32", "connectivity", "appended")}'
            f'{d.array([1], "Int32", "offsets", "appended")}</Verts>\n'
            f'<Lines>{d.array([0, 1], "Int32", "connectivity", "appended")}{d.array([2], "Int32", "offsets", "appended")}</Lines>\n'
            f'<Strips>{d.array(conn, "Int32", "connectivity", "appended")}{d.array(offs, "Int32", "offsets", "appended")}</Strips>')
    write("strips.vtp", d.finish(piece(body, polys=0, strips=6, verts=1, lines=1), "raw"))

    d = Doc("PolyData", h64=False)
    p0 = polys_arrays(d, "binary")
    conn = [i for q in QUADS for i in q]
    offs = [4 * (k + 1) for k in range(6)]
    p1 = (f'<Points>{d.array(flat_points(POINTS, 3.0), "Float64", "Points", "binary", 3)}</Points>\n'
          f'<Polys>{d.array(conn, "Int32", "connectivity", "binary")}{d.array(offs, "Int32", "offsets", "binary")}</Polys>')
    body = ('<PolyData>'
            '<Piece NumberOfPoints="8" NumberOfPolys="6">' + p0 + '</Piece>\n'
            '<Piece NumberOfPoints="8" NumberOfPolys="6">' + p1 + '</Piece></PolyData>')
    write("two_pieces.vtp", d.finish(body))

    d = Doc("UnstructuredGrid", h64=True)
    write("grid_ascii.vtu", d.finish(grid_cube(d, "ascii", "Int64")))

    # Mixed cells: face 0 as two triangles, face 1 as a polygon, face 2 as a
    # pixel (corners a b d c), faces 3-5 as quads; a vertex and a line cell.
    d = Doc("UnstructuredGrid", h64=True, compress=True)
    cells = []
    a, b, c, e = QUADS[0]
    cells += [(5, [a, b, c]), (5, [a, c, e]), (1, [3]), (7, list(QUADS[1]))]
    a, b, c, e = QUADS[2]
    cells += [(8, [a, b, e, c]), (3, [0, 6])]
    cells += [(9, list(q)) for q in QUADS[3:]]
    conn, offs, types = [], [], []
    for t, ids in cells:
        conn += ids
        offs.append(len(conn))
        types.append(t)
    body = (f'<UnstructuredGrid><Piece NumberOfPoints="8" NumberOfCells="{len(cells)}">\n'
            f'<Points>{d.array(flat_points(POINTS), "Float32", "Points", "appended", 3)}</Points>\n'
            f'<Cells>{d.array(conn, "Int64", "connectivity", "appended")}{d.array(offs, "Int64", "offsets", "appended")}'
            f'{d.array(types, "UInt8", "types", "appended")}</Cells>\n</Piece></UnstructuredGrid>')
    write("grid_mixed.vtu", d.finish(body, "raw"))


ZEROS = 699040  # points: 16,776,960 bytes of Float64 zeros


def zeros_file(points, claimed=None):
    """A PolyData of `points` points at the origin in one raw appended LZMA
    block (claimed: the block's size as its header gives it, default the
    true one), and one triangle."""
    data = bytes(24 * points)
    z = COMPRESSORS["lzma"][1](data)
    size = claimed if claimed is not None else len(data)
    appended = header([1, size, size, len(z)], True) + z
    body = (f'<PolyData><Piece NumberOfPoints="{size // 24}" NumberOfPolys="1">\n'
            '<Points><DataArray type="Float64" NumberOfComponents="3" format="appended" offset="0"/></Points>\n'
            '<Polys><DataArray type="Int32" Name="connectivity" format="ascii">0 1 2</DataArray>'
            '<DataArray type="Int32" Name="offsets" format="ascii">3</DataArray></Polys>\n</Piece></PolyData>')
    return (b'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" '
            b'header_type="UInt64" compressor="vtkLZMADataCompressor">\n' + body.encode() +
            b'\n<AppendedData encoding="raw">\n   _' + appended + b'\n</AppendedData>\n</VTKFile>\n'), len(z)


def seams():
    d = Doc("PolyData", h64=False)
    def part(quads, ghosts=None):
        conn = [i for q in quads for i in q]
        offs = [4 * (k + 1) for k in range(len(quads))]
        cd = ""
        if ghosts is not None:
            cd = f'<CellData>{d.array(ghosts, "UInt8", "vtkGhostType", "binary")}</CellData>\n'
        return (f'<Piece NumberOfPoints="8" NumberOfPolys="{len(quads)}">\n{cd}'
                f'<Points>{d.array(flat_points(POINTS), "Float64", "Points", "binary", 3)}</Points>\n'
                f'<Polys>{d.array(conn, "Int32", "connectivity", "binary")}{d.array(offs, "Int32", "offsets", "binary")}'
                f'</Polys></Piece>')
    body = "<PolyData>" + part(QUADS[:3]) + "\n" + part(QUADS[3:] + [QUADS[0]], [0, 0, 0, 1]) + "</PolyData>"
    write("seam_pieces.vtp", d.finish(body))


def parallel():
    """pcube.pvtp, pcube.pvtu and their pieces; the bad .pvtp files."""
    os.makedirs(os.path.join(HERE, "pcube"), exist_ok=True)
    halves = [(QUADS[:3], None), (QUADS[3:] + [QUADS[0]], [0, 0, 0, 1])]
    for k, (quads, ghosts) in enumerate(halves):
        conn = [i for q in quads for i in q]
        offs = [4 * (j + 1) for j in range(len(quads))]
        d = Doc("PolyData", h64=True)
        cd = f'<CellData>{d.array(ghosts, "UInt8", "vtkGhostType", "appended")}</CellData>\n' if ghosts else ""
        body = (f'<Points>{d.array(flat_points(POINTS), "Float64", "Points", "appended", 3)}</Points>\n'
                f'<Polys>{d.array(conn, "Int64", "connectivity", "appended")}'
                f'{d.array(offs, "Int64", "offsets", "appended")}</Polys>')
        inner = piece(body, polys=len(quads)).replace("<Points>", cd + "<Points>", 1)
        write(f"pcube/pcube_{k}.vtp", d.finish(inner, "raw"))
        d = Doc("UnstructuredGrid", h64=True, compress="lz4" if k == 1 else False)
        cd = f'<CellData>{d.array(ghosts, "UInt8", "vtkGhostType", "appended")}</CellData>\n' if ghosts else ""
        body = (f'<UnstructuredGrid><Piece NumberOfPoints="8" NumberOfCells="{len(quads)}">\n{cd}'
                f'<Points>{d.array(flat_points(POINTS), "Float64", "Points", "appended", 3)}</Points>\n'
                f'<Cells>{d.array(conn, "Int64", "connectivity", "appended")}{d.array(offs, "Int64", "offsets", "appended")}'
                f'{d.array([9] * len(quads), "UInt8", "types", "appended")}</Cells>\n</Piece></UnstructuredGrid>')
        write(f"pcube/pcube_{k}.vtu", d.finish(body, "raw"))

    def pfile(kind, sources, ext):
        lines = [f'<?xml version="1.0"?>', f'<VTKFile type="P{kind}" version="1.0" byte_order="LittleEndian" '
                 f'header_type="UInt64">', f'<P{kind} GhostLevel="1">',
                 '<PPoints><PDataArray type="Float64" Name="Points" NumberOfComponents="3"/></PPoints>']
        lines += [f'<Piece Source="{s}"/>' if s else '<Piece/>' for s in sources]
        lines += [f'</P{kind}>', '</VTKFile>', '']
        return "\n".join(lines).encode()

    write("pcube.pvtp", pfile("PolyData", ["pcube/pcube_0.vtp", "pcube/pcube_1.vtp", None], "vtp"))
    write("pcube.pvtu", pfile("UnstructuredGrid", ["pcube/pcube_0.vtu", "pcube/pcube_1.vtu"], "vtu"))
    write("bad_piece_missing.pvtp", pfile("PolyData", ["pcube/pcube_0.vtp", "pcube/none.vtp"], "vtp"))
    write("bad_piece_twice.pvtp", pfile("PolyData", ["pcube/pcube_0.vtp", "pcube/pcube_1.vtp", "pcube/../pcube/pcube_0.vtp"], "vtp"))
    write("bad_piece_type.pvtp", pfile("PolyData", ["pcube/pcube_0.vtu"], "vtp"))


def ratios():
    data, packed = zeros_file(ZEROS)
    write("lzma_zeros.vtp", data)
    # The same block claiming just over 8192 times its bytes (in whole points).
    claimed = -(-(8192 * packed + 65) // 24) * 24
    write("xml_lzma_ratio.vtp", zeros_file(ZEROS, claimed)[0], True)


def multiblock():
    os.makedirs(os.path.join(HERE, "rve"), exist_ok=True)
    d = Doc("PolyData", h64=True, compress=True)
    write("rve/a.vtp", d.finish(piece(polys_arrays(d, "appended", itype="Int64")), "raw"))
    d = Doc("UnstructuredGrid", h64=False)
    write("rve/b.vtu", d.finish(grid_cube(d, "binary", "Int32", [c + 0.5 for c in flat_points(POINTS)])))
    write("rve.vtm", b'<?xml version="1.0"?>\n<VTKFile type="vtkMultiBlockDataSet" version="1.0">\n'
          b'<vtkMultiBlockDataSet>\n<Block index="0" name="warps">\n'
          b'<DataSet index="0" name="warp_0" file="rve/a.vtp"/>\n<DataSet index="1" name="empty"/>\n'
          b'<Block index="1" name="wefts"><DataSet index="0" name="weft_0" file="rve/b.vtu"></DataSet></Block>\n'
          b'</Block>\n</vtkMultiBlockDataSet>\n</VTKFile>\n')
    write("bad_missing.vtm", b'<?xml version="1.0"?>\n<VTKFile type="vtkMultiBlockDataSet" version="1.0">\n'
          b'<vtkMultiBlockDataSet><DataSet index="0" file="rve/a.vtp"/>\n<DataSet index="1" file="rve/none.vtp"/>\n'
          b'</vtkMultiBlockDataSet>\n</VTKFile>\n')
    write("bad_image.vtm", b'<?xml version="1.0"?>\n<VTKFile type="vtkMultiBlockDataSet" version="1.0">\n'
          b'<vtkMultiBlockDataSet><DataSet index="0" file="rve/image.vti"/>\n'
          b'</vtkMultiBlockDataSet>\n</VTKFile>\n')


def bad():
    conn = [i for q in QUADS for i in q]
    offs = [4 * (k + 1) for k in range(6)]

    # A tetrahedron among the cells (cell 1), ascii.
    d = Doc("UnstructuredGrid")
    body = (f'<UnstructuredGrid><Piece NumberOfPoints="8" NumberOfCells="2">\n'
            f'<Points>{d.array(flat_points(POINTS), "Float64", "Points", "ascii", 3)}</Points>\n'
            f'<Cells>{d.array([0, 1, 2, 0, 1, 2, 4], "Int64", "connectivity", "ascii")}'
            f'{d.array([3, 7], "Int64", "offsets", "ascii")}\n'
            f'{d.array([5, 10], "UInt8", "types", "ascii")}</Cells>\n</Piece></UnstructuredGrid>')
    write("xml_tetra.vtu", d.finish(body), True)

    # A point index out of range in face 2.
    d = Doc("PolyData")
    c2 = list(conn)
    c2[9] = 9
    body = (f'<Points>{d.array(flat_points(POINTS), "Float32", "Points", "ascii", 3)}</Points>\n'
            f'<Polys>{d.array(c2, "Int32", "connectivity", "ascii")}{d.array(offs, "Int32", "offsets", "ascii")}</Polys>')
    write("xml_index_out_of_range.vtp", d.finish(piece(body)), True)

    # A NaN coordinate at point 5 (binary).
    d = Doc("PolyData")
    pts = flat_points(POINTS)
    pts[16] = float("nan")
    body = (f'<Points>{d.array(pts, "Float64", "Points", "binary", 3)}</Points>\n'
            f'<Polys>{d.array(conn, "Int32", "connectivity", "binary")}{d.array(offs, "Int32", "offsets", "binary")}</Polys>')
    write("xml_nan.vtp", d.finish(piece(body)), True)

    # Not well-formed: a DataArray closed by the wrong tag (line 4).
    write("xml_not_wellformed.vtp",
          b'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0">\n<PolyData><Piece NumberOfPoints="0">\n'
          b'<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii"></Points>\n</Piece></PolyData>\n'
          b'</VTKFile>\n', True)

    # ImageData is no surface.
    write("xml_image.vtp",
          b'<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0">\n<ImageData WholeExtent="0 1 0 1 0 1"/>\n'
          b'</VTKFile>\n', True)

    # A parallel file.
    write("xml_parallel.vtp",
          b'<?xml version="1.0"?>\n<VTKFile type="PPolyData" version="1.0">\n<PPolyData GhostLevel="0">\n'
          b'<Piece Source="part_0.vtp"/>\n</PPolyData>\n</VTKFile>\n', True)

    # A compressor VTK does not have.
    write("xml_unknown_compressor.vtp",
          b'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" '
          b'header_type="UInt64" compressor="vtkZstdDataCompressor">\n<PolyData/>\n</VTKFile>\n', True)

    # An LZ4 block and an xz stream that do not decode (bytes flipped).
    for name, comp in (("xml_lz4_corrupt.vtp", "lz4"), ("xml_lzma_corrupt.vtp", "lzma")):
        d = Doc("PolyData", compress=comp)
        body = polys_arrays(d, "appended")
        data = bytearray(d.finish(piece(body), "raw"))
        start = data.index(b'raw">\n   _') + 10 + 8 * 4  # the points' first compressed bytes (past the '_' and header)
        for i in range(start, start + 8):
            data[i] ^= 0x5A
        write(name, bytes(data), True)

    # Bytes after a block's compressed stream (inside the size its header
    # gives): zlib and xz streams end on their own, so these are refused.
    for name, comp in (("xml_zlib_trailing.vtp", "zlib"), ("xml_lzma_trailing.vtp", "lzma")):
        d = Doc("PolyData", compress=comp)
        pack = COMPRESSORS[comp][1]
        pts = raw(flat_points(POINTS), "Float32")
        packed = pack(pts) + b"\0\0\0"
        h = header([1, len(pts), len(pts), len(packed)], True)
        pa = f'<DataArray type="Float32" Name="Points" NumberOfComponents="3" format="binary">{b64(h)}{b64(packed)}</DataArray>'
        body = (f'<Points>{pa}</Points>\n<Polys>{d.array(conn, "Int32", "connectivity", "binary")}'
                f'{d.array(offs, "Int32", "offsets", "binary")}</Polys>')
        write(name, d.finish(piece(body)), True)

    # An LZMA array claiming 30 M values in a few hundred bytes: more than
    # 8192 times its bytes, refused before memory is set aside for it.
    d = Doc("PolyData", compress="lzma")
    data = d.finish(piece(polys_arrays(d, "appended"), n_points=10000000), "raw")
    write("xml_lzma_huge_count.vtp", data, True)

    # A character outside base64 in the inline connectivity (its tag on line 5).
    d = Doc("PolyData")
    cc = d.array(conn, "Int32", "connectivity", "binary").replace("\n", "\n!", 1)
    body = (f'<Points>{d.array(flat_points(POINTS), "Float32", "Points", "ascii", 3)}</Points>\n<Polys>\n{cc}\n'
            f'{d.array(offs, "Int32", "offsets", "binary")}</Polys>')
    write("xml_bad_base64.vtp", d.finish(piece(body)), True)

    # Raw appended data cut short inside the connectivity.
    d = Doc("PolyData")
    body = polys_arrays(d, "appended")
    data = d.finish(piece(body), "raw")
    cut = data.index(b'raw">\n   _') + 8 + (8 + 96) + (8 + 96) + 8 + 10  # inside the offsets' 24 bytes
    write("xml_truncated_appended.vtp", data[:cut], True)

    # A zlib block that does not inflate (its bytes flipped).
    d = Doc("PolyData", compress=True)
    body = polys_arrays(d, "appended")
    data = bytearray(d.finish(piece(body), "raw"))
    start = data.index(b'raw">\n   _') + 8 + 8 * 4 + 2  # past the points' header and the zlib header bytes
    for i in range(start, start + 6):
        data[i] ^= 0xA5
    write("xml_zlib_corrupt.vtp", bytes(data), True)

    # A size header that does not match the values expected.
    d = Doc("PolyData", h64=False)
    h = header([8 * 3 * 4 - 4], False)
    pts = raw(flat_points(POINTS), "Float32")
    pa = f'<DataArray type="Float32" Name="Points" NumberOfComponents="3" format="binary">{b64(h)}{b64(pts)}</DataArray>'
    body = (f'<Points>{pa}</Points>\n<Polys>{d.array(conn, "Int32", "connectivity", "binary")}'
            f'{d.array(offs, "Int32", "offsets", "binary")}</Polys>')
    write("xml_size_mismatch.vtp", d.finish(piece(body)), True)

    # Offsets that decrease at cell 3.
    d = Doc("PolyData")
    o2 = list(offs)
    o2[3] = 8
    body = (f'<Points>{d.array(flat_points(POINTS), "Float32", "Points", "ascii", 3)}</Points>\n'
            f'<Polys>{d.array(conn, "Int32", "connectivity", "ascii")}{d.array(o2, "Int32", "offsets", "ascii")}</Polys>')
    write("xml_offsets_decrease.vtp", d.finish(piece(body)), True)

    # A billion points claimed with 24 bytes of data.
    d = Doc("PolyData")
    body = polys_arrays(d, "appended")
    data = d.finish(piece(body, n_points=1000000000), "raw")
    write("xml_huge_count.vtp", data, True)

    # Lines only.
    d = Doc("PolyData")
    body = (f'<Points>{d.array(flat_points(POINTS), "Float32", "Points", "ascii", 3)}</Points>\n'
            f'<Lines>{d.array([0, 1], "Int32", "connectivity", "ascii")}{d.array([2], "Int32", "offsets", "ascii")}</Lines>')
    write("xml_lines_only.vtp", d.finish(piece(body, polys=0, lines=1)), True)

    # Not VTK at all.
    write("xml_not_vtk.vtu", b'<?xml version="1.0"?>\n<svg width="10" height="10"></svg>\n', True)


if __name__ == "__main__":
    good()
    seams()
    parallel()
    ratios()
    multiblock()
    bad()
