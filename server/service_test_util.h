// What the service's in-process tests share (server/*_test.cc): a data directory per test,
// a small valid scene submitted from the service's own blob store, a baker's ConnectRequest,
// and waits for the planner's asynchronous steps.
#pragma once

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "rpc/auth.h"
#include "rpc/convert.h"
#include "server/render_service.h"

namespace rad {
namespace pb = radiosity::v1;

inline std::string DataDir(const std::string& name) {
  const std::filesystem::path d =
      std::filesystem::path(::testing::TempDir()) / "render_service_test" / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

// A closed unit box with an emitting ceiling patch: a valid scene.
inline constexpr const char* kMtl = "newmtl w\nKd 0.5 0.5 0.5\nnewmtl l\nKd 0 0 0\nKe 5 5 5\n";
inline constexpr const char* kObj =
    "mtllib m.mtl\nusemtl w\n"
    "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nv 0 1 0\nv 1 1 0\nv 1 1 1\nv 0 1 1\n"
    "f 1 2 3\nf 1 3 4\nf 5 8 7\nf 5 7 6\nf 1 5 6\nf 1 6 2\nf 2 6 7\nf 2 7 3\n"
    "f 3 7 8\nf 3 8 4\nf 4 8 5\nf 4 5 1\n"
    "usemtl l\nv 0.4 0.99 0.4\nv 0.6 0.99 0.4\nv 0.6 0.99 0.6\nv 0.4 0.99 0.6\n"
    "f 9 11 10\nf 9 12 11\n";

inline pb::SubmitJobRequest Request(RenderService* s) {
  pb::SubmitJobRequest req;
  for (auto [name, text] : {std::pair{"room.obj", kObj}, std::pair{"m.mtl", kMtl}}) {
    pb::SceneFile* f = req.add_files();
    f->set_name(name);
    *f->mutable_digest() = ToProto(*s->blobs()->Put(text));
  }
  req.set_scene("room.obj");
  req.mutable_spec()->mutable_bake()->set_texel_size(0.1);
  return req;
}

inline pb::ConnectRequest Baker(const std::string& renderer) {
  pb::ConnectRequest c;
  c.set_kind(pb::WORKER_KIND_BAKER);
  c.set_gl_renderer(renderer);
  c.set_threads(1);
  c.set_version(BuildVersion());
  return c;
}

// Leases until some task comes (the planner adds tasks asynchronously) or ~5 s pass.
inline std::vector<pb::Task> LeaseSoon(RenderService* s, const std::string& worker, int n = 1) {
  for (int i = 0; i < 250; ++i) {
    auto t = s->workers()->Lease(worker, n);
    if (t.ok() && !t->empty()) return *t;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return {};
}

// Waits (up to ~2 s) for the planner to mark a job FAILED.
inline void WaitUntilFailed(RenderService* s, const std::string& job_id) {
  for (int i = 0; i < 100 && s->GetJob(job_id)->state() != pb::JOB_STATE_FAILED; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

}  // namespace rad
