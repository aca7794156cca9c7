// The dynamic symbols of an ELF shared object, read from the file (no dlopen): what
// `torquelab check-plugin` needs to know about a plugin before it is ever loaded.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace torquelab::cli {

struct ElfSymbol {
  std::string name;
  uint8_t binding = 0;  // STB_LOCAL 0, STB_GLOBAL 1, STB_WEAK 2, STB_GNU_UNIQUE 10
  bool defined = false;  // st_shndx != SHN_UNDEF
};

/// Not an ELF file, not 64-bit little-endian, not a shared object, or truncated: the message
/// names the file and what was wrong.
class ElfError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Every entry of .dynsym (the symbols dlopen/dlsym see). Throws ElfError.
std::vector<ElfSymbol> dynamic_symbols(const std::filesystem::path& file);

/// The same from the file's bytes (`what` names it in errors).
std::vector<ElfSymbol> dynamic_symbols(const std::vector<unsigned char>& bytes, const std::string& what);

/// The defined STB_GNU_UNIQUE symbols: each keeps dlclose from unmapping the library.
std::vector<std::string> gnu_unique_symbols(const std::vector<ElfSymbol>& symbols);

}  // namespace torquelab::cli
