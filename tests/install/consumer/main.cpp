// A host project using the installed SDK: writes and reads back an array on a thread pool.
#include <cstdio>
#include <vector>

#include <remapdp/core/thread_pool.hpp>
#include <remapdp/io/npy.hpp>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  std::vector<float> squares(1000);
  remapdp::ThreadPool pool(2);
  pool.parallel_for(squares.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) squares[i] = static_cast<float>(i * i);
  });
  remapdp::io::write_npy(argv[1], squares.data(), {10, 100});
  const auto back = remapdp::io::read_npy(argv[1]).to_vector<float>();
  if (back != squares) {
    std::fprintf(stderr, "consumer: round trip through .npy changed the data\n");
    return 1;
  }
  std::printf("consumer: ok\n");
  return 0;
}
