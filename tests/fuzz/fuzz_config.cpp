// libFuzzer target: a TOML configuration through the loader and its checks.
#include <cstddef>
#include <cstdint>
#include <string>

#include "kp/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  kp::Config cfg;
  std::string error;
  if (kp::load_config_text(text, "fuzz.toml", cfg, error)) (void)kp::validate_config(cfg, error);
  return 0;
}
