#include "occplan/scene/allocator.h"

#include <algorithm>
#include <cstdlib>
#include <mutex>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace occplan {

bool RetainFreedHeap(std::size_t trim_threshold_bytes, std::size_t mmap_threshold_bytes) {
#if defined(__GLIBC__)
  for (const char* variable :
       {"MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_", "MALLOC_MMAP_MAX_", "MALLOC_TOP_PAD_",
        "GLIBC_TUNABLES"})
    if (std::getenv(variable) != nullptr) return false;  // the user's own settings win
  static std::mutex mutex;
  static std::size_t trim_applied = 0, mmap_applied = 0;
  const std::lock_guard<std::mutex> lock(mutex);
  bool ok = true;
  // A setting counts as applied only when mallopt took it: an allocator that replaces glibc's
  // (AddressSanitizer's, a preloaded one) refuses every call, and each call has to say so.
  if (mmap_threshold_bytes > mmap_applied) {
    const bool applied =
        mmap_threshold_bytes == kNeverMmap
            ? mallopt(M_MMAP_MAX, 0) == 1
            : mallopt(M_MMAP_THRESHOLD, static_cast<int>(mmap_threshold_bytes)) == 1;
    if (applied) mmap_applied = mmap_threshold_bytes;
    ok = applied && ok;
  }
  if (trim_threshold_bytes > trim_applied) {
    const bool applied = mallopt(M_TRIM_THRESHOLD, static_cast<int>(trim_threshold_bytes)) == 1;
    if (applied) trim_applied = trim_threshold_bytes;
    ok = applied && ok;
  }
  return ok;
#else
  (void)trim_threshold_bytes;
  (void)mmap_threshold_bytes;
  return false;
#endif
}

}  // namespace occplan
