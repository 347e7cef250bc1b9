// Shared set-up for GL tests: one EGL context per test process (llvmpipe through the
// surfaceless platform; a GPU's device platform where RAD_TEST_GPU=N is set).
#pragma once

#include <cstdlib>
#include <memory>

#include <gtest/gtest.h>

#include "core/bake/bake_pipeline.h"
#include "worker/bake/egl_context.h"
#include "worker/bake/gl_gatherer.h"

namespace rad::testing {

inline EglContext* SharedGl() {
  static std::unique_ptr<EglContext> ctx = [] {
    EglOptions o;
    if (const char* g = std::getenv("RAD_TEST_GPU")) o.gpu = std::atoi(g);
    auto c = EglContext::Create(o);
    if (!c.ok()) {
      std::fprintf(stderr, "no GL 4.5 context: %s\n", std::string(c.status().message()).c_str());
      return std::unique_ptr<EglContext>();
    }
    std::fprintf(stderr, "GL_RENDERER: %s\n", (*c)->renderer().c_str());
    return *std::move(c);
  }();
  return ctx.get();
}

#define RAD_REQUIRE_GL()                                                \
  do {                                                                  \
    if (::rad::testing::SharedGl() == nullptr)                          \
      GTEST_FAIL() << "no EGL/GL 4.5 context (Mesa llvmpipe expected)"; \
  } while (0)

struct Baked {
  Atlas atlas;
  SolveResult result;
  std::string renderer;
  GlGathererStats stats;
};

inline Baked Bake(const Scene& scene, const BakeSettings& bs, GlGathererOptions go = {},
                  int shards = 1) {
  Baked b;
  auto prepared = PrepareBakeOf(scene, bs);
  EXPECT_TRUE(prepared.ok()) << prepared.status();
  b.atlas = prepared->atlas;
  go.hemicube_resolution = bs.hemicube_resolution;
  if (bs.batch_size > 0) go.batch_size = bs.batch_size;
  // Transport as the bake settings ask (on by default, as in rad-baker bake).
  go.transport = GlGathererOptions::ForBake(bs).transport;
  go.transport_memory_bytes = GlGathererOptions::ForBake(bs).transport_memory_bytes;
  go.lod_pixels = GlGathererOptions::ForBake(bs).lod_pixels;
  auto g = GlGatherer::Create(prepared->scene, b.atlas, go);
  EXPECT_TRUE(g.ok()) << g.status();
  b.renderer = (*g)->Renderer();
  SolveOptions so;
  so.shards = shards;
  auto r = SolveRadiosity(prepared->scene, b.atlas, bs, g->get(), so);
  EXPECT_TRUE(r.ok()) << r.status();
  b.result = *std::move(r);
  b.stats = (*g)->stats();
  return b;
}

}  // namespace rad::testing
