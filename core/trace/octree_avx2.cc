// The octree traversal kernel built for AVX2 + FMA (8-wide boxes and triangle packets in
// one instruction each); octree.cc picks it at run time when the CPU supports it.
#include "core/trace/octree.h"

#define RAD_OCTREE_KERNEL_NS octree_avx2
#include "core/trace/octree_traverse.inc"
#undef RAD_OCTREE_KERNEL_NS

namespace rad::octree_avx2 {
bool Supported() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }
}  // namespace rad::octree_avx2
