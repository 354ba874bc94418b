// The zip framing of a checkpoint file, checked before LibTorch reads it (private to
// occplan_train; see docs/reliability.md, "Fuzzing").
//
// LibTorch reads a checkpoint through caffe2::serialize::PyTorchStreamReader, a thin layer over
// miniz, unpickles its pickles and compiles its TorchScript class records. LibTorch 1.13 is not
// safe on damaged archives (docs/reliability.md, "Fuzzing", lists what the fuzzer found): its
// zip layer leaks when opening an archive fails half-way or a record cannot be extracted,
// allocates whatever size a record claims and checks no CRC-32 (a damaged checkpoint loads with
// damaged weights); its unpickler allocates what a memo index or a length claims, reads past the
// stack on unbalanced opcodes, builds tensors that reach past their storage and leaks values
// that contain themselves; its TorchScript compiler crashes on small edits of the class records.
// CheckArchiveFraming accepts only archives of the form LibTorch's writer gives an OutputArchive
// (all occplan's checkpoints are), every part of which LibTorch reads safely.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace occplan::train {

/// CRC-32 (ISO 3309, as zip records it) of `size` bytes at `data`.
std::uint32_t Crc32(const char* data, std::size_t size);

/// Throws std::runtime_error saying what is wrong (one line, no file name) unless `bytes` is a
/// zip archive with:
///   - an end-of-central-directory record closing the file (no archive comment), preceded by a
///     zip64 end-of-central-directory locator and record when there is one, all on disk 0 and
///     agreeing on the directory's entries, size and offset;
///   - a central directory of at least one entry, before those records;
///   - entries that are files (not directories), not encrypted, under 4 GiB, with distinct names
///     (compared ignoring case, as LibTorch looks them up), whose local header and data lie
///     between the start of the file and the central directory, and whose data is stored, or
///     deflated (one complete stream inflating to at most 16 MiB), with the size and CRC-32
///     their entry records;
///   - a first entry named "<archive>/..." and a stored record "<archive>/version" holding a
///     decimal number in the range of file format versions this LibTorch reads;
///   - stored pickles ("*.pkl", "*.debug_pkl") of protocol 2 that use only the opcodes
///     LibTorch's unpickler reads, with every argument inside the record, balanced stacks and
///     MARKs, memo indices in order, no second reference to a list or dict, values nested at
///     most 256 deep, only the globals LibTorch's writer uses for occplan's modules, and
///     storages ("<archive>/<pickle>/<key>") and tensor views that fit their records;
///   - TorchScript class records ("<archive>/code/....py") that declare one class of attributes
///     the way LibTorch's writer does.
void CheckArchiveFraming(const std::string& bytes);

}  // namespace occplan::train
