#pragma once
// How sdv's programs wait inside OpenMP regions. libgomp's default is to spin (about 300 000
// iterations) before a waiting thread sleeps. On cores that other work shares, the spinning
// thread holds a core its partner needs: measured on a 2-core machine beside a 2-thread sdv_train,
// a 2-thread SAC update took 92 ms instead of 9-12 with passive waiting, the quickstart's dataset
// step made 5 environment steps a second instead of 130. Passive waiting costs about 2-8% on an
// idle machine (paired alternating runs, 2 threads). So the programs wait passively unless the
// user chose otherwise (OMP_WAIT_POLICY or GOMP_SPINCOUNT set, e.g. OMP_WAIT_POLICY=active for
// the last few percent on dedicated cores). Results are the same either way: the policy changes
// how threads wait, never what they compute.
namespace sdv::programs {
/// Called first in main(). libgomp reads OMP_WAIT_POLICY once, when it is loaded (before main),
/// so where neither OMP_WAIT_POLICY nor GOMP_SPINCOUNT is set this sets OMP_WAIT_POLICY=passive
/// and starts the same program again with the same arguments (Linux: the file /proc/self/exe
/// names, so the process keeps its name). Where that cannot be done the program simply runs on
/// with OpenMP's default.
void wait_passively_unless_chosen(char** argv);
}
