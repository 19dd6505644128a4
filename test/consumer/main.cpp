// Links the installed holocl, selects a device and runs one FFT round trip through the public API.
#include <complex>
#include <cstdio>
#include <holocl/holocl.hpp>
#include <vector>

int main() {
  try {
    holocl::Device dev = holocl::Device::select();
    const std::size_t rows = 32, cols = 48;
    std::vector<std::complex<float>> x(rows * cols);
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = {float(i % 7), float(i % 5)};
    boost::compute::buffer buf(dev.context(), x.size() * sizeof(x[0]));
    dev.queue().enqueue_write_buffer(buf, 0, buf.size(), x.data());
    auto plan = dev.fft().plan({rows, cols, 1}, holocl::Precision::f32);
    plan->forward(dev.queue(), buf);
    plan->inverse(dev.queue(), buf);
    std::vector<std::complex<float>> y(x.size());
    dev.queue().enqueue_read_buffer(buf, 0, buf.size(), y.data());
    double err = 0;
    for (std::size_t i = 0; i < x.size(); ++i) err = std::max(err, double(std::abs(y[i] - x[i])));
    std::printf("holocl %s on %s: FFT round trip max error %.2e\n", holocl::version(), dev.info().name.c_str(), err);
    return err < 1e-4 ? 0 : 1;
  } catch (const holocl::Error& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
