#include <sdv/core/binary_io.hpp>
#include <sdv/core/checks.hpp>
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/io/progress.hpp>

#include "temp_dir.hpp"

#include <gtest/gtest.h>

#include <filesystem>

using namespace sdv;

TEST(Rng, SameSeedSameStream) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next();
    EXPECT_EQ(x, b.next());
    (void)c;
  }
  EXPECT_NE(Rng(42).next(), Rng(43).next());
}

TEST(Rng, UniformIndexIsUniform) {
  Rng rng(7);
  std::vector<int> counts(10, 0);
  const int n = 100000;
  for (int i = 0; i < n; ++i) ++counts[rng.uniform_index(10)];
  for (int c : counts) EXPECT_NEAR(c, n / 10, 5 * std::sqrt(n * 0.1 * 0.9));
  EXPECT_THROW(rng.uniform_index(0), InvalidArgument);
}

TEST(Rng, NormalMoments) {
  Rng rng(3);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.01);
}

TEST(Rng, StateRoundTripContinuesStream) {
  Rng a(5);
  a.normal();  // leaves a spare normal in the state
  const auto st = a.state();
  Rng b(999);
  b.set_state(st);
  EXPECT_TRUE(a == b);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.normal(), b.normal());
}

TEST(Error, MessageNamesWhereExpectedGot) {
  try {
    throw InvalidArgument("wrong thing", "place", "3", "4");
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "place: wrong thing (expected 3, got 4)");
    EXPECT_EQ(e.expected(), "3");
    EXPECT_EQ(e.got(), "4");
  }
}

TEST(Checks, ShapeAndFinite) {
  Matrix<float> m = Matrix<float>::Zero(2, 3);
  EXPECT_NO_THROW(check_shape(m, 2, 3, "m", "t"));
  try {
    check_shape(m, 3, 3, "m", "t");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.expected(), "3x3");
    EXPECT_EQ(e.got(), "2x3");
  }
  m(1, 2) = std::numeric_limits<float>::quiet_NaN();
  try {
    check_finite(m, "m", "t");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("row 1, column 2"), std::string::npos);
  }
}

// The scratch-directory helper the file-writing tests rely on: if it leaked or shared paths, those
// tests would pass on one run and collide on the next (or with a second clone's `ctest -j`).
TEST(TempDir, RemovedOnScopeExitEarlyReturnAndThrowAndUnique) {
  namespace fs = std::filesystem;
  std::string kept;
  {
    const sdv::tests::TempDir a("core"), b("core");
    EXPECT_NE(a.str(), b.str());
    EXPECT_TRUE(fs::is_directory(a.str()));
    EXPECT_EQ(fs::path(a.file("x.bin")).parent_path(), fs::path(a.str()));
    fs::create_directories(a.file("sub"));
    write_file_atomically(a.file("sub/x.bin"), std::string("12"));
    kept = a.str();
  }
  EXPECT_FALSE(fs::exists(kept));

  const auto early_return = [&](bool stop) {
    const sdv::tests::TempDir d("core");
    kept = d.str();
    write_file_atomically(d.file("y.bin"), std::string("3"));
    if (stop) return 1;
    return 0;
  };
  EXPECT_EQ(early_return(true), 1);
  EXPECT_FALSE(fs::exists(kept));

  try {
    const sdv::tests::TempDir d("core");
    kept = d.str();
    write_file_atomically(d.file("z.bin"), std::string("4"));
    throw InvalidArgument("a test failure", "TempDir test");
  } catch (const InvalidArgument&) {
  }
  EXPECT_FALSE(fs::exists(kept));
}

TEST(BinaryIo, RoundTripAndTruncation) {
  const sdv::tests::TempDir dir("core");
  const std::string path = dir.file("bin_test.bin");
  BinaryWriter w;
  w.put<std::int32_t>(-7);
  w.put_string("hello");
  Matrix<double> m = Matrix<double>::Random(3, 2);
  w.put_matrix(m);
  w.finish();
  write_file_atomically(path, w.bytes());
  {
    auto r = BinaryReader::from_file(path);
    r.verify_checksum();
    EXPECT_EQ(r.get<std::int32_t>("i"), -7);
    EXPECT_EQ(r.get_string("s"), "hello");
    EXPECT_EQ(r.get_matrix<double>("m", 3, 2), m);
    r.expect_end();
  }
  // A flipped byte fails the checksum.
  std::string bytes = w.bytes();
  bytes[10] ^= 1;
  BinaryReader bad(bytes, "flipped");
  EXPECT_THROW(bad.verify_checksum(), IoError);
  // A truncated body names the field.
  BinaryReader cut(w.bytes().substr(0, 20), "cut");
  cut.get<std::int32_t>("i");
  try {
    cut.get_string("s");
    cut.get_matrix<double>("m");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("'m'"), std::string::npos) << e.what();
  }
  // A huge declared size is refused before allocating.
  BinaryWriter h;
  h.put<std::uint64_t>(1ull << 40);
  h.put<std::uint64_t>(1ull << 40);
  BinaryReader huge(h.bytes(), "huge");
  EXPECT_THROW(huge.get_matrix<float>("big"), IoError);
  EXPECT_THROW(BinaryReader::from_file("/nonexistent/sdv/file"), IoError);
}

// fill_normal is the stream of normal() calls: the same values in double, within float rounding
// in float (vectorised single-precision transform), and the spare carried across calls either way.
TEST(Rng, FillNormalIsTheStreamOfNormalCalls) {
  for (Index n : {Index(1), Index(2), Index(7), Index(128), Index(301)}) {
    Rng a(17), b(17), c(17);
    (void)a.normal();  // start with a spare pending
    (void)b.normal();
    (void)c.normal();
    std::vector<double> want(static_cast<std::size_t>(n) + 3), got_d(want.size());
    std::vector<float> got_f(want.size());
    for (auto& x : want) x = a.normal();
    b.fill_normal(got_d.data(), n);  // split across two calls: the spare must carry over
    b.fill_normal(got_d.data() + n, 3);
    c.fill_normal(got_f.data(), n);
    c.fill_normal(got_f.data() + n, 3);
    for (std::size_t i = 0; i < want.size(); ++i) {
      EXPECT_EQ(got_d[i], want[i]) << "n " << n << ", i " << i;
      EXPECT_NEAR(got_f[i], want[i], 2e-5 * std::max(1.0, std::abs(want[i]))) << "n " << n << ", i " << i;
    }
    EXPECT_EQ(a, b);  // same generator state afterwards (spare included)
  }
}

// The progress display: skipped work (--models, --resume) moves the bar but not the rate, so the
// time left is not computed as if it had been done at this run's speed; log output is plain lines.
TEST(Progress, SkippedWorkIsNotCountedInTheRate) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    io::Progress p(f, /*tty=*/0, /*plain_every=*/0.0);
    const int t = p.add("seed 0");
    p.start(t, "models", 1000, 900);
    p.update(t, 900);
    const std::string fresh = p.line(t);
    EXPECT_NE(fresh.find(" 90% 900/1000 steps"), std::string::npos) << fresh;
    EXPECT_NE(fresh.find("0.0 steps/s, ? left"), std::string::npos) << fresh;  // nothing run yet
    p.finish(t, "final", 950);
    EXPECT_NE(p.line(t).find("950/1000"), std::string::npos) << p.line(t);
  }
  std::rewind(f);
  char buf[4096] = {};
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  const std::string out(buf, n);
  EXPECT_EQ(out.find('\x1b'), std::string::npos) << "no terminal escapes in a log";
  EXPECT_NE(out.find("seed 0         models"), std::string::npos) << out;
  EXPECT_NE(out.find("done in"), std::string::npos) << out;
  EXPECT_EQ(io::Progress::duration(65), "1m05s");
  EXPECT_EQ(io::Progress::duration(3 * 3600 + 120), "3h02m");
  EXPECT_EQ(io::Progress::duration(12.4), "12s");
}

#include <sdv/io/csv_logger.hpp>

#include <fstream>
#include <sstream>

// A run resumed by a program that logs more columns (appended at the end) keeps the old rows up
// to the checkpoint, padded with NaN, so every row has the new header's width.
TEST(CsvLogger, ResumeKeepsRowsUpToTheStepAndPadsThoseOfAnOlderNarrowerLog) {
  const sdv::tests::TempDir dir("core");
  const std::string path = dir.file("resume.csv");
  {
    std::ofstream f(path);
    f << "epoch,score\n1,10\n2,20\n3,30\n";
  }
  {
    auto log = sdv::io::CsvLogger::resume(path, {"epoch", "score", "length", "falls"}, 2);
    log.row({3, 31, 400, 0.5});
  }
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), "epoch,score,length,falls\n1,10,nan,nan\n2,20,nan,nan\n3,31,400,0.5\n");
  // The same columns: rows kept as they were.
  {
    auto log = sdv::io::CsvLogger::resume(path, {"epoch", "score", "length", "falls"}, 1);
  }
  std::ifstream again(path);
  std::stringstream t2;
  t2 << again.rdbuf();
  EXPECT_EQ(t2.str(), "epoch,score,length,falls\n1,10,nan,nan\n");
}

// ---------------------------------------------------------------------------------------------
// Signals held back while sdv computes (oneDNN's gemm:jit must never run a handler: the heap
// breaks; tests/signals/signal_stress.cpp shows it on the real kernels).
#include <sdv/io/deferred_signals.hpp>

#include <atomic>
#include <thread>

namespace {
std::atomic<int> g_usr1_calls{0};
extern "C" void count_usr1(int) { g_usr1_calls.fetch_add(1); }
}  // namespace

TEST(DeferredSignals, ATerminationWaitsToBeTakenInThisAndLaterThreads) {
  ASSERT_FALSE(io::DeferredSignals::blocked_here(SIGTERM));
  {
    io::DeferredSignals held;  // SIGINT and SIGTERM
    EXPECT_TRUE(io::DeferredSignals::blocked_here(SIGTERM));
    EXPECT_TRUE(io::DeferredSignals::blocked_here(SIGINT));
    bool in_thread = false;
    std::thread([&] { in_thread = io::DeferredSignals::blocked_here(SIGTERM); }).join();
    EXPECT_TRUE(in_thread) << "threads started later inherit the mask";
    EXPECT_EQ(held.take(), 0);
    EXPECT_FALSE(held.pending());
    raise(SIGTERM);  // would end this test program, were it not held back
    EXPECT_TRUE(held.pending());
    EXPECT_EQ(held.take(), SIGTERM);
    EXPECT_FALSE(held.pending());
    EXPECT_EQ(held.take(), 0);
  }
  EXPECT_FALSE(io::DeferredSignals::blocked_here(SIGTERM)) << "the mask is restored";
}

TEST(DeferredSignals, AHandlerRunsOnlyWhereTheSignalIsLetThrough) {
  struct sigaction sa {}, old {};
  sa.sa_handler = count_usr1;
  sigemptyset(&sa.sa_mask);
  ASSERT_EQ(sigaction(SIGUSR1, &sa, &old), 0);
  g_usr1_calls = 0;
  {
    io::DeferredSignals held(io::DeferredSignals::AllAsynchronous{});
    EXPECT_TRUE(io::DeferredSignals::blocked_here(SIGUSR1));
    EXPECT_TRUE(io::DeferredSignals::blocked_here(SIGINT));
    EXPECT_FALSE(io::DeferredSignals::blocked_here(SIGSEGV)) << "faults cannot wait";
    held.deliver();  // nothing pending: no change
    raise(SIGUSR1);
    EXPECT_EQ(g_usr1_calls.load(), 0) << "held back";
    held.deliver();
    EXPECT_EQ(g_usr1_calls.load(), 1) << "let through by deliver()";
    EXPECT_TRUE(io::DeferredSignals::blocked_here(SIGUSR1)) << "and held back again";
    raise(SIGUSR1);
    EXPECT_EQ(g_usr1_calls.load(), 1);
  }
  EXPECT_EQ(g_usr1_calls.load(), 2) << "still pending at the end: delivered as the mask is restored";
  EXPECT_FALSE(io::DeferredSignals::blocked_here(SIGUSR1));
  sigaction(SIGUSR1, &old, nullptr);
}

#if defined(_OPENMP)
TEST(DeferredSignals, OpenMpThreadsThatExistAreHeldBackToo) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(2);
  int unblocked = 0;
#pragma omp parallel reduction(+ : unblocked)
  unblocked += io::DeferredSignals::blocked_here(SIGUSR2) ? 0 : 1;  // the pool exists now
  EXPECT_EQ(unblocked, 2);
  {
    io::DeferredSignals held({SIGUSR2}, /*openmp_pool=*/true);
    int blocked = 0, threads = 0;
#pragma omp parallel reduction(+ : blocked, threads)
    {
      blocked += io::DeferredSignals::blocked_here(SIGUSR2) ? 1 : 0;
      threads += 1;
    }
    EXPECT_EQ(threads, 2);
    EXPECT_EQ(blocked, 2);
  }
  omp_set_num_threads(saved);
}
#endif
