// The command line's INPUT... forms, read into one RVE.
//
// Each input is one of: a mesh file (STL, OBJ, PLY, OFF, VTK, VTP, VTU: one
// tow, or one tow per shell / group on request), a folder (its mesh files,
// sorted by name, each as above), a VTK multiblock file (.vtm: the files it
// names, in its order, each as above), a parallel VTK file (.pvtp, .pvtu:
// one mesh made of its piece files), or an RVE in HDF5 (.h5/.hdf5: its tows,
// domain, periodicity and units). Tows are numbered in the order the inputs
// are given. The provenance records every file read with its SHA-256 and
// size, a parallel file's pieces included.
#pragma once

#include "core/rve.h"
#include "io/mesh_formats.h"

#include <string>
#include <vector>

namespace rve::io {

struct InputOptions {
  ReadOptions mesh;  // split_shells / split_groups for mesh files
  bool hash = true;  // SHA-256 of each file into the provenance (else left empty)
};

// Throws rve::Error naming the input when it does not exist, has an unknown
// extension, a folder holds no mesh file, or a file is malformed; naming the
// file, the tow and the vertex when a coordinate lies beyond float32's range
// (the detection's float boxes cannot hold it; the codecs take any finite
// double), and the file when an HDF5 RVE, the only input, holds no tow. When several
// HDF5 RVEs or a mix of HDF5 and mesh files are given, the domain is the union
// of the HDF5 domains and the tows' bounds.
Rve read_inputs(const std::vector<std::string>& inputs, const InputOptions& opt = {});

// The files read_inputs would read for `inputs`, in order (folders expanded;
// a .vtm, then the files it names; a .pvtp or .pvtu, then its piece files).
std::vector<std::string> expand_inputs(const std::vector<std::string>& inputs);

// Fills the SHA-256 of every input file of `p` (files hashed in parallel, on
// the current TBB arena), for a read with InputOptions::hash off. Throws
// rve::Error naming a file that cannot be read.
void hash_inputs(Provenance& p);

}  // namespace rve::io
