#include "torquelab/elf_symbols.h"

#include <elf.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>

namespace torquelab::cli {
namespace {

template <class T>
T read_at(const std::vector<unsigned char>& b, uint64_t off, const std::string& what, const char* item) {
  if (off > b.size() || b.size() - off < sizeof(T))
    throw ElfError(what + ": truncated ELF file (" + item + " at byte " + std::to_string(off) + " is past its end, " +
                   std::to_string(b.size()) + " bytes)");
  T v;
  std::memcpy(&v, b.data() + off, sizeof(T));
  return v;
}

}  // namespace

std::vector<ElfSymbol> dynamic_symbols(const std::vector<unsigned char>& b, const std::string& what) {
  if (b.size() < EI_NIDENT || std::memcmp(b.data(), ELFMAG, SELFMAG) != 0)
    throw ElfError(what + ": not an ELF file (no \\x7fELF magic): expected a shared library built by "
                          "torquelab_add_controller");
  if (b[EI_CLASS] != ELFCLASS64 || b[EI_DATA] != ELFDATA2LSB)
    throw ElfError(what + ": not a 64-bit little-endian ELF file: expected one for this machine (x86-64)");
  const auto eh = read_at<Elf64_Ehdr>(b, 0, what, "the ELF header");
  if (eh.e_type != ET_DYN)
    throw ElfError(what + ": ELF type " + std::to_string(eh.e_type) +
                   ", not a shared object (ET_DYN): expected a MODULE library (lib<name>.so)");
  if (eh.e_shentsize != sizeof(Elf64_Shdr))
    throw ElfError(what + ": section header size " + std::to_string(eh.e_shentsize) + ", expected " +
                   std::to_string(sizeof(Elf64_Shdr)));
  std::vector<Elf64_Shdr> sections;
  for (uint64_t i = 0; i < eh.e_shnum; ++i)
    sections.push_back(read_at<Elf64_Shdr>(b, eh.e_shoff + i * sizeof(Elf64_Shdr), what, "a section header"));
  std::vector<ElfSymbol> out;
  for (const Elf64_Shdr& s : sections) {
    if (s.sh_type != SHT_DYNSYM) continue;
    if (s.sh_link >= sections.size()) throw ElfError(what + ": .dynsym names no valid string table");
    const Elf64_Shdr& strtab = sections[s.sh_link];
    if (s.sh_entsize != sizeof(Elf64_Sym))
      throw ElfError(what + ": .dynsym entry size " + std::to_string(s.sh_entsize) + ", expected " +
                     std::to_string(sizeof(Elf64_Sym)));
    for (uint64_t off = 0; off + sizeof(Elf64_Sym) <= s.sh_size; off += sizeof(Elf64_Sym)) {
      const auto sym = read_at<Elf64_Sym>(b, s.sh_offset + off, what, "a symbol");
      ElfSymbol e;
      e.binding = ELF64_ST_BIND(sym.st_info);
      e.defined = sym.st_shndx != SHN_UNDEF;
      if (sym.st_name >= strtab.sh_size) throw ElfError(what + ": a symbol name lies outside .dynstr");
      const uint64_t start = strtab.sh_offset + sym.st_name;
      if (start >= b.size()) throw ElfError(what + ": truncated ELF file (.dynstr past its end)");
      const uint64_t limit = std::min<uint64_t>(b.size(), strtab.sh_offset + strtab.sh_size);
      uint64_t end = start;
      while (end < limit && b[end] != 0) ++end;
      e.name.assign(reinterpret_cast<const char*>(b.data() + start), end - start);
      out.push_back(std::move(e));
    }
  }
  return out;
}

std::vector<ElfSymbol> dynamic_symbols(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ElfError(file.string() + ": cannot open");
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return dynamic_symbols(bytes, file.string());
}

std::vector<std::string> gnu_unique_symbols(const std::vector<ElfSymbol>& symbols) {
  std::vector<std::string> out;
  for (const ElfSymbol& s : symbols)
    if (s.defined && s.binding == STB_GNU_UNIQUE) out.push_back(s.name);
  return out;
}

}  // namespace torquelab::cli
