#include "core/util/crash.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstring>
#include <mutex>
#include <string>

namespace rad {
namespace {

std::string g_message;    // built once, written with async-signal-safe write(2)
char g_context[2][2048];  // double-buffered: the writer fills the idle one, then flips
std::atomic<int> g_context_index{0};
std::atomic<size_t> g_context_size[2] = {0, 0};

void OnCrash(int sig) {
  (void)!write(2, g_message.data(), g_message.size());
  const int i = g_context_index.load();
  (void)!write(2, g_context[i], g_context_size[i].load());
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

}  // namespace

void SetCrashContext(const std::string& text) {
  static std::mutex mu;
  std::lock_guard<std::mutex> lock(mu);
  const int next = 1 - g_context_index.load();
  const size_t n = std::min(text.size(), sizeof(g_context[next]));
  std::memcpy(g_context[next], text.data(), n);
  g_context_size[next] = n;
  g_context_index = next;
}

void InstallCrashHandler(const char* program, int argc, char** argv) {
  g_message = std::string("\n") + program + " crashed; reproduce with:\n  ";
  for (int i = 0; i < argc; ++i) {
    if (i > 0) g_message += ' ';
    g_message += argv[i];
  }
  g_message += '\n';
  for (int sig : {SIGSEGV, SIGABRT, SIGFPE, SIGBUS}) std::signal(sig, OnCrash);
}

}  // namespace rad
