#include "core/crash.h"

#include <unistd.h>

#include <csignal>
#include <cstring>
#include <string>

namespace rad {
namespace {

std::string g_message;  // built once, written with async-signal-safe write(2)

void OnCrash(int sig) {
  (void)!write(2, g_message.data(), g_message.size());
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

}  // namespace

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
