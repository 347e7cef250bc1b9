// Every worker task can be rerun alone: on SIGSEGV, SIGABRT, SIGFPE or SIGBUS the process
// prints "<program> crashed; reproduce with:" and its own command line, then dies of the
// same signal (so exit codes and core dumps stay as they were).
#pragma once

#include <string>

namespace rad {

void InstallCrashHandler(const char* program, int argc, char** argv);

// Extra lines printed after the command line on a crash (e.g. how to rerun the task that was
// running alone); empty clears. At most 2000 bytes are kept.
void SetCrashContext(const std::string& text);

}  // namespace rad
