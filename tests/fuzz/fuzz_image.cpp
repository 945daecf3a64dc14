// Image decoding through stb (PNG, JPEG, BMP) as data/image_io.hpp does it:
// the size limits, the channel rules of camera images (3) and masks (1), BGR
// order, and the tensor conversions. The first byte picks the spec.
#include <mssplace/data/image_io.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t sel = data[0];
  data::ImageSpec spec;
  spec.channels = (sel & 3) == 1 ? 1 : (sel & 3) == 2 ? 3 : 0;
  const auto order = (sel & 4) ? data::ColorOrder::bgr : data::ColorOrder::rgb;
  data::Image8 img;
  if (!fuzz::accepted([&] { img = data::decode_image(fuzz::bytes(data + 1, size - 1), "fuzz.png", spec, order); }))
    return 0;
  FUZZ_ASSERT(img.width > 0 && img.height > 0 && img.width <= data::max_image_side && img.height <= data::max_image_side);
  FUZZ_ASSERT(img.pixels.size() == static_cast<std::size_t>(img.width) * img.height * img.channels);
  if (img.channels == 3) {
    const auto t = data::image_to_tensor(img);
    for (index_t i = 0; i < t.numel(); ++i) FUZZ_ASSERT(std::isfinite(t[i]));
  }
  if (img.channels == 1) (void)data::mask_to_tensor(img);
  return 0;
}
