// Every worker task can be rerun alone: on SIGSEGV, SIGABRT, SIGFPE or SIGBUS the process
// prints "<program> crashed; reproduce with:" and its own command line, then dies of the
// same signal (so exit codes and core dumps stay as they were).
#pragma once

namespace rad {

void InstallCrashHandler(const char* program, int argc, char** argv);

}  // namespace rad
