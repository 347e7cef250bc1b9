// rad-bench dispatch: the server's task dispatch under load. A RenderService with its real
// durable store (SQLite WAL, synchronous=FULL) served over gRPC on loopback; hundreds of
// simulated workers (each its own Connect session) lease noop tasks in batches and complete
// them in batches, as rad-baker/rad-tracer serve do. Prints dispatches per second and memory.
#pragma once

#include <string>

namespace rad {

struct DispatchBenchOptions {
  int workers = 200;  // simulated workers (sessions)
  int tasks = 20000;  // noop tasks
  int batch = 8;      // tasks per LeaseTasks call (and per CompleteTasks)
  int threads = 16;   // client threads driving the workers round-robin
  std::string out_dir;
};

int DispatchBench(const DispatchBenchOptions& o);

}  // namespace rad
