#pragma once
// Which source and compiler built this program: sdv's version, the git commit of the checkout
// (marked when tracked files differed from it), the compiler and the build type. Generated at
// build time (examples/build_info.cmake) into a translation unit of its own, so a new commit
// relinks the programs without recompiling them. Printed by every program's --version and
// written into sdv_train's report.json, so a result names the binary that made it.
namespace sdv::programs {
const char* build_info();
}
