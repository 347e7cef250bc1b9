# rpc/: what every gRPC party shares (server, workers, client): proto <-> core conversions,
# channels and tokens, the blob client. rad_rpc_tasks (task payloads) is for the server and
# the workers only; the client links rad_rpc alone (no solver, no tracer, no GL).
rad_library(rad_rpc SOURCES convert.cc grpc_status.cc auth.cc blob_client.cc
  DEPS rad_cas rad_grpc_proto rad_util)
rad_library(rad_rpc_tasks SOURCES task_codec.cc DEPS rad_rpc rad_bake_core rad_trace_core)
