// Finds and loads the landmark network's module (landmarks/engine.h).
#include "landmarks/engine.h"

#include "mesh/error.h"

#include <dlfcn.h>
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <mutex>
#include <vector>

// Defined where the module's code is linked in (the tests, the benchmarks); null in the command
// line, which loads the module instead.
extern "C" const cleftplate::NetworkModule* cleftplate_network_module() __attribute__((weak));

namespace cleftplate {

namespace {

constexpr const char* kModuleName = "libcleftplate_network.so";

std::atomic<bool> single_threaded{false};

/// CLEFTPLATE_NETWORK_MODULE when set; else beside the executable (a build tree, an installed
/// copy), then in the build tree that made this executable.
std::vector<std::filesystem::path> module_candidates() {
  std::vector<std::filesystem::path> candidates;
  // An installation that keeps the module elsewhere says where.
  if (const char* path = std::getenv("CLEFTPLATE_NETWORK_MODULE"); path && *path) return {path};
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) candidates.push_back(self.parent_path() / kModuleName);
#ifdef CLEFTPLATE_MODULE_DIR
  candidates.push_back(std::filesystem::path(CLEFTPLATE_MODULE_DIR) / kModuleName);
#endif
  return candidates;
}

const NetworkModule* load_module() {
  if (cleftplate_network_module) return cleftplate_network_module();
  std::string errors;
  for (const auto& path : module_candidates()) {
    if (!std::filesystem::exists(path)) continue;
    // Local: the module's symbols stay its own; it finds the project's in this executable.
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      errors += std::string(" ") + dlerror() + ";";
      continue;
    }
    using Entry = const NetworkModule* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(handle, "cleftplate_network_module"));
    if (!entry) {
      errors += " " + path.string() + " is not the landmark network's module;";
      continue;
    }
    const NetworkModule* module = entry();
    if (module->version != kNetworkModuleVersion) {
      errors += " " + path.string() + " belongs to another build of cleftplate;";
      continue;
    }
    return module;  // never unloaded: torch's threads and allocations live as long as the process
  }
  throw InputError(std::string("the landmark network's module (") + kModuleName + ") could not be loaded:" +
                   (errors.empty() ? std::string(" it was not found;") : errors) +
                   " give the landmarks (--landmarks FILE) and the type (--type) to design without the network");
}

std::shared_future<const NetworkModule*>& loading() {
  static std::shared_future<const NetworkModule*> future;
  return future;
}

std::mutex& loading_mutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

void preload_network_module() {
  std::lock_guard lock(loading_mutex());
  if (!loading().valid()) loading() = std::async(std::launch::async, load_module).share();
}

const NetworkModule& network_module() {
  preload_network_module();
  std::shared_future<const NetworkModule*> future;
  {
    std::lock_guard lock(loading_mutex());
    future = loading();
  }
  const NetworkModule& module = *future.get();
  static std::once_flag threads;
  if (single_threaded) std::call_once(threads, [&] { module.single_threaded_kernels(); });
  return module;
}

void set_single_threaded_kernels() {
  // The BLAS may be OpenBLAS with its own threads (the reference BLAS has none); torch's own pool
  // follows when the module is loaded.
  using SetThreads = void (*)(int);
  if (auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(1);
  single_threaded = true;
  bool loaded = false;
  {
    std::lock_guard lock(loading_mutex());
    loaded = loading().valid() && loading().wait_for(std::chrono::seconds(0)) == std::future_status::ready;
  }
  try {
    if (loaded || cleftplate_network_module) network_module();
  } catch (const std::exception&) {
    // A module that failed to load says so when it is used.
  }
}

namespace {
void heap_on_huge_pages() {
  // Where the kernel gives transparent huge pages to regions that ask (its "madvise" mode), the
  // heap asks for them: a page fault then maps 2 MB, not 4 kB. A design of a 50k-triangle scan
  // touches some 90 MB for the first time (about 22,000 faults at 4 kB, half of them in the heap),
  // and on a virtual machine a fault can cost 10 µs. The heap is grown first, by 256 MB of address
  // space (not of memory: pages are made when touched), so that the advice covers what a design
  // uses.
  constexpr size_t kAdvised = size_t{256} << 20, kHuge = size_t{2} << 20;
  mallopt(M_TOP_PAD, static_cast<int>(kAdvised));
  void* volatile grown = malloc(16 << 20);  // volatile: kept, to move the heap's end
  const auto from = (reinterpret_cast<uintptr_t>(grown) + kHuge - 1) / kHuge * kHuge;
  const auto end = reinterpret_cast<uintptr_t>(sbrk(0));
  free(grown);
  mallopt(M_TOP_PAD, 64 << 20);
  // Not the heap's end (glibc fell back to mapping the main arena): nothing to advise.
  if (end > from && end - from <= 2 * kAdvised) madvise(reinterpret_cast<void*>(from), end - from, MADV_HUGEPAGE);
}
}  // namespace

void keep_freed_memory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // blocks below 32 MB come from the heap, not from mmap
  mallopt(M_TRIM_THRESHOLD, 1 << 30);   // the heap's top is trimmed only beyond 1 GB
  // A thread's arena grows in 64 MB heaps, and glibc unmaps a heap as soon as it is empty,
  // whatever the trim threshold; a top pad of a whole heap keeps them mapped.
  mallopt(M_TOP_PAD, 64 << 20);
  heap_on_huge_pages();
}

}  // namespace cleftplate
