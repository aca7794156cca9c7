# Hardens one lcm-gen'd C++ header (lcmtypes/CMakeLists.txt runs this on each after lcm-gen):
# lcm-gen 1.3's decoders trust the lengths in the buffer. A variable-length array is resized to
# its count field before the decoder checks that the buffer holds that many elements, so a
# 40-byte joint_command_t claiming 2^31 joints allocates (and zero-fills) 16 GB, and a negative
# count throws std::length_error out of decode(); a string length below 1 makes
# std::string::assign throw. Every array element takes at least one byte of the buffer and every
# string at least its NUL, so the decoder now returns -1 (malformed) for a count below 0 or above
# the bytes left, and for a string length below 1, before anything is allocated.
# Usage: cmake -Dheader=FILE -P harden_decoders.cmake
file(READ "${header}" text)
string(REGEX REPLACE "\n( +)this->([A-Za-z0-9_]+)\\.resize\\(this->([A-Za-z0-9_]+)\\);"
       "\n\\1if(this->\\3 < 0 || this->\\3 > maxlen - pos) return -1;  // torquelab: harden_decoders.cmake\n\\1this->\\2.resize(this->\\3);"
       text "${text}")
string(REGEX REPLACE "if\\(__([A-Za-z0-9_]+)_len__ > maxlen - pos\\) return -1;"
       "if(__\\1_len__ < 1 || __\\1_len__ > maxlen - pos) return -1;  // torquelab: harden_decoders.cmake"
       text "${text}")
file(WRITE "${header}" "${text}")
