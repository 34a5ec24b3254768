// A fuzz target without libFuzzer, for the gcc build the tests run in: every file of the
// seed corpus, then random mutations of them for a bounded time, through the target's
// LLVMFuzzerTestOneInput. It is not coverage-guided (scripts/fuzz.sh runs libFuzzer with
// clang for that), but every input meets the target's own checks, and a crash, a sanitizer
// report (in the sanitized build) or an exception the target lets out fails the test. The
// mutations are seeded, so a failure repeats; the input that failed is written to
// `replay-crash.bin` in the working folder.
// Usage: replay_<target> SECONDS SEED CORPUS_FOLDER
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

constexpr std::size_t kMaxLen = 8192;  // as scripts/fuzz.sh's -max_len, twice over

// The input being run, for the signal handler: write(2) is async-signal-safe.
const std::string* g_current = nullptr;

void on_crash(int sig) {
  if (g_current != nullptr) {
    const int fd = ::open("replay-crash.bin", O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      (void)!::write(fd, g_current->data(), g_current->size());
      ::close(fd);
    }
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void run(const std::string& input) {
  g_current = &input;
  LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(input.data()), input.size());
  g_current = nullptr;
}

// JSON's own syntax and the values that have found bugs before: nesting, numbers beyond
// double and uint64, escapes, a duplicate key.
const std::vector<std::string> kTokens = {"[",
                                          "]",
                                          "{",
                                          "}",
                                          ",",
                                          ":",
                                          "\"k\":",
                                          "\"k\":1,\"k\":2",
                                          "[[[[[[[[",
                                          "]]]]]]]]",
                                          "{\"a\":{\"a\":{\"a\":",
                                          "1e400",
                                          "-1e-400",
                                          "18446744073709551616",
                                          "-0",
                                          "0.5",
                                          "\"\\u0000\"",
                                          "\"\\ud800\"",
                                          "\"\\u00e9\"",
                                          "true",
                                          "null",
                                          "\"\xff\"",
                                          "\xef\xbb\xbf"};

std::string mutate(std::string s, const std::vector<std::string>& corpus, std::mt19937_64& rng) {
  auto pick = [&](std::size_t n) {
    return n == 0 ? 0 : std::uniform_int_distribution<std::size_t>(0, n - 1)(rng);
  };
  const int edits = 1 + static_cast<int>(pick(4));
  for (int e = 0; e < edits; ++e) {
    const std::size_t at = pick(s.size() + 1);
    switch (pick(6)) {
      case 0:  // flip a byte
        if (!s.empty()) s[pick(s.size())] ^= static_cast<char>(1u << pick(8));
        break;
      case 1:  // a random byte
        s.insert(at, 1, static_cast<char>(pick(256)));
        break;
      case 2:  // cut a piece out
        if (at < s.size()) s.erase(at, 1 + pick(64));
        break;
      case 3:  // a token
        s.insert(at, kTokens[pick(kTokens.size())]);
        break;
      case 4: {  // repeat a piece: nesting and width grow fast
        if (s.empty()) break;
        const std::size_t from = pick(s.size()),
                          len = 1 + pick(std::min<std::size_t>(s.size() - from, 16));
        const std::string piece = s.substr(from, len);
        for (std::size_t k = 1 + pick(64); k > 0; --k) s.insert(at, piece);
        break;
      }
      default: {  // splice in part of another seed
        const std::string& other = corpus[pick(corpus.size())];
        const std::size_t from = pick(other.size() + 1);
        s.insert(at, other.substr(from, pick(other.size() - from + 1)));
      }
    }
  }
  if (s.size() > kMaxLen) s.resize(kMaxLen);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s SECONDS SEED CORPUS_FOLDER\n", argv[0]);
    return 2;
  }
  const double seconds = std::atof(argv[1]);
  std::mt19937_64 rng(std::strtoull(argv[2], nullptr, 10));
  std::vector<std::string> corpus;
  for (const auto& f : std::filesystem::directory_iterator(argv[3])) {
    std::ifstream in(f.path(), std::ios::binary);
    corpus.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  if (corpus.empty()) {
    std::fprintf(stderr, "%s: no seeds in %s\n", argv[0], argv[3]);
    return 2;
  }
  for (int sig : {SIGABRT, SIGSEGV, SIGILL, SIGFPE, SIGBUS}) std::signal(sig, on_crash);
  for (const auto& seed : corpus) run(seed);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  std::size_t runs = corpus.size();
  while (std::chrono::steady_clock::now() < end) {
    for (int k = 0; k < 16; ++k, ++runs)
      run(mutate(corpus[std::uniform_int_distribution<std::size_t>(0, corpus.size() - 1)(rng)],
                 corpus, rng));
  }
  std::printf("%s: %zu inputs (%zu seeds) in %.0f s, no finding\n", argv[0], runs, corpus.size(),
              seconds);
  return 0;
}
