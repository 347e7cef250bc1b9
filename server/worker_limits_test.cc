// The server's rules for workers it cannot trust and jobs it cannot finish (issue 15, items
// 5-7): a worker of another build is refused at Connect, a worker id acts only with its
// session's secret, max_tasks is clamped, and jobs past the job time limit or pinned to a GL
// renderer no connected baker has fail with a reason that says so. The same rules with real
// processes: tests/hardening_test.sh.
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "rpc/task_codec.h"
#include "server/render_service.h"
#include "server/service_test_util.h"

namespace rad {
namespace {

TEST(WorkerRules, AnotherBuildIsRefusedAndAWorkerIdActsOnlyWithItsSessionSecret) {
  ServiceOptions o;
  o.data_dir = DataDir("sessions");
  auto s = *RenderService::Create(o);
  s->Start();
  pb::ConnectRequest old = Baker("r");
  old.set_version("0.0.9 0123456789ab");
  auto refused = s->workers()->Connect(old);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.status().message().find("0.0.9 0123456789ab"), std::string::npos);
  EXPECT_NE(refused.status().message().find(BuildVersion()), std::string::npos);

  auto a = *s->workers()->Connect(Baker("r"));
  auto b = *s->workers()->Connect(Baker("r"));
  EXPECT_EQ(a.secret.size(), 32u);
  EXPECT_NE(a.secret, b.secret);
  EXPECT_TRUE(s->workers()->CheckSession(a.id, a.secret).ok());
  EXPECT_EQ(s->workers()->CheckSession(a.id, b.secret).code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(s->workers()->CheckSession(a.id, "").code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(s->workers()->CheckSession("baker-99-000000", a.secret).code(),
            absl::StatusCode::kNotFound);
  s->workers()->Disconnect(a.id);
  EXPECT_EQ(s->workers()->CheckSession(a.id, a.secret).code(), absl::StatusCode::kNotFound);
  s->Shutdown();
}

TEST(WorkerRules, MaxTasksIsClampedNotTrusted) {
  ServiceOptions o;
  o.data_dir = DataDir("clamp");
  auto s = *RenderService::Create(o);
  s->Start();
  const std::string w = s->workers()->Connect(Baker("r"))->id;
  EXPECT_EQ(s->workers()->Lease(w, 0).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(s->workers()->Lease(w, 1 << 30).ok()) << "clamped to 256, not refused";
  s->Shutdown();
}

TEST(WorkerRules, AJobPastItsTimeLimitFails) {
  ServiceOptions o;
  o.data_dir = DataDir("time_limit");
  o.max_job_seconds = 0.3;
  auto s = *RenderService::Create(o);
  s->Start();
  auto job = *s->Submit(Request(s.get()));
  s->EnforceJobLimits();
  EXPECT_NE(s->GetJob(job.id())->state(), pb::JOB_STATE_FAILED) << "not yet past the limit";
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  s->EnforceJobLimits();
  const pb::Job failed = *s->GetJob(job.id());
  EXPECT_EQ(failed.state(), pb::JOB_STATE_FAILED);
  EXPECT_NE(failed.error().find("ran past the job time limit of 8.33333e-05 h"), std::string::npos)
      << failed.error();
  s->Shutdown();
}

// The bake is pinned to renderer A by the first baker that leased a gather task; that baker
// leaves and only a baker of renderer B remains: the job fails after unserved_job_seconds
// instead of waiting for ever (and holding a planner slot).
TEST(WorkerRules, ABakePinnedToARendererNoBakerHasFails) {
  ServiceOptions o;
  o.data_dir = DataDir("unserved");
  o.unserved_job_seconds = 0.3;
  auto s = *RenderService::Create(o);
  s->Start();
  auto job = *s->Submit(Request(s.get()));
  const std::string a = s->workers()->Connect(Baker("renderer A"))->id;
  ASSERT_EQ(LeaseSoon(s.get(), a).size(), 1u);
  (void)s->workers()->Connect(Baker("renderer B"));
  s->EnforceJobLimits();  // A is still here
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  s->EnforceJobLimits();
  EXPECT_NE(s->GetJob(job.id())->state(), pb::JOB_STATE_FAILED) << "served by A all along";
  s->workers()->Disconnect(a);  // its task goes back to the queue
  s->EnforceJobLimits();        // the clock starts
  EXPECT_NE(s->GetJob(job.id())->state(), pb::JOB_STATE_FAILED);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  s->EnforceJobLimits();
  const pb::Job failed = *s->GetJob(job.id());
  EXPECT_EQ(failed.state(), pb::JOB_STATE_FAILED);
  EXPECT_NE(
      failed.error().find(
          "no connected baker has the GL renderer \"renderer A\" this job's bake is pinned to"),
      std::string::npos)
      << failed.error();
  s->Shutdown();
}

// A lightmap blob's header whose dimensions multiply past 2^64 (2^30 x 2^30 x 4 texels of 12
// bytes: 3 * 2^64, which wrapped to 0 and matched an empty blob) is refused, not allocated.
TEST(TaskCodec, LightmapDimensionsThatOverflowAreRefused) {
  const int32_t dims[3] = {1 << 30, 1 << 30, 4};
  const std::string bomb(reinterpret_cast<const char*>(dims), sizeof(dims));
  EXPECT_EQ(UnpackLightmap(bomb).status().code(), absl::StatusCode::kInvalidArgument);
  Lightmap lm;
  lm.width = 3;
  lm.height = 2;
  lm.pages = 2;
  lm.texels.assign(12, vec3(0.25f, 0.5f, 1.0f));
  auto back = UnpackLightmap(PackLightmap(lm));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->width, 3);
  EXPECT_EQ(back->pages, 2);
  EXPECT_EQ(back->texels[11].y, 0.5f);
  EXPECT_FALSE(UnpackLightmap(PackLightmap(lm) + "x").ok());
}

}  // namespace
}  // namespace rad
