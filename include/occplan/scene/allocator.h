// One place for occplan's opt-in glibc allocator settings (see docs/benchmarks.md).
#pragma once

#include <cstddef>
#include <limits>

namespace occplan {

/// `mmap_threshold_bytes` for RetainFreedHeap meaning "serve every block from the heap": glibc
/// caps M_MMAP_THRESHOLD at 32 MiB, so larger blocks (a batch's 500×500 attention maps) would
/// still come as fresh, page-faulting mmap pages; this value sets M_MMAP_MAX = 0 instead.
inline constexpr std::size_t kNeverMmap = std::numeric_limits<std::size_t>::max();

/// Asks glibc to keep at least `trim_threshold_bytes` of freed heap in the process (mallopt
/// M_TRIM_THRESHOLD) and, when `mmap_threshold_bytes` > 0, to serve blocks below that size from
/// the heap instead of fresh mmap pages (M_MMAP_THRESHOLD; kNeverMmap: no block is mmapped).
/// Process-wide and monotonic: a call never lowers a value an earlier call set, so callers
/// (scene generation, the model) may opt in in any order. Does nothing and returns false when the
/// user set MALLOC_TRIM_THRESHOLD_, MALLOC_MMAP_THRESHOLD_, MALLOC_MMAP_MAX_, MALLOC_TOP_PAD_ or
/// GLIBC_TUNABLES, or the C library is not glibc; returns false, too, when the allocator refuses
/// a setting (one that replaces glibc's malloc, e.g. AddressSanitizer's), and a refused setting
/// is asked for again by the next call.
bool RetainFreedHeap(std::size_t trim_threshold_bytes, std::size_t mmap_threshold_bytes = 0);

}  // namespace occplan
