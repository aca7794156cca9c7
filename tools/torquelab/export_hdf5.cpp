// The HDF5 writer, through libhdf5's C API (Debian's libhdf5-dev). Compiled only when CMake's
// FindHDF5 found it (TORQUELAB_HAVE_HDF5); otherwise write_hdf5 says how to get it.
#include <algorithm>
#include <stdexcept>

#include "torquelab/export_writers.h"

#ifdef TORQUELAB_HAVE_HDF5
#include <hdf5.h>
#endif

namespace torquelab::cli {

#ifndef TORQUELAB_HAVE_HDF5
bool have_hdf5() { return false; }
void write_hdf5(const Export&, const std::string& file) {
  throw std::runtime_error("cannot write '" + file +
                           "': this build has no HDF5 (install libhdf5-dev, e.g. scripts/setup, and configure the "
                           "build again); --format csv works without it");
}
#else
namespace {

/// Closes an HDF5 handle at scope exit.
struct Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  Handle(hid_t i, herr_t (*c)(hid_t), const std::string& what) : id(i), close(c) {
    if (id < 0) throw std::runtime_error(what);
  }
  ~Handle() {
    if (id >= 0) close(id);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
};

hid_t utf8_string_type() {
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

void string_attribute(hid_t on, const char* name, const std::string& value, const std::string& file) {
  Handle type(utf8_string_type(), H5Tclose, "HDF5 string type");
  Handle space(H5Screate(H5S_SCALAR), H5Sclose, "HDF5 scalar space");
  Handle a(H5Acreate2(on, name, type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           "'" + file + "': cannot create attribute " + name);
  const char* p = value.c_str();
  if (H5Awrite(a.id, type.id, &p) < 0) throw std::runtime_error("'" + file + "': cannot write attribute " + name);
}

void strings_attribute(hid_t on, const char* name, const std::vector<std::string>& values, const std::string& file) {
  Handle type(utf8_string_type(), H5Tclose, "HDF5 string type");
  const hsize_t dims[1] = {values.size()};
  Handle space(values.empty() ? H5Screate(H5S_NULL) : H5Screate_simple(1, dims, nullptr), H5Sclose, "HDF5 space");
  Handle a(H5Acreate2(on, name, type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           "'" + file + "': cannot create attribute " + name);
  std::vector<const char*> p;
  for (const auto& v : values) p.push_back(v.c_str());
  if (!values.empty() && H5Awrite(a.id, type.id, p.data()) < 0)
    throw std::runtime_error("'" + file + "': cannot write attribute " + name);
}

void int_attribute(hid_t on, const char* name, int64_t value, const std::string& file) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose, "HDF5 scalar space");
  Handle a(H5Acreate2(on, name, H5T_STD_I64LE, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           "'" + file + "': cannot create attribute " + name);
  if (H5Awrite(a.id, H5T_NATIVE_INT64, &value) < 0)
    throw std::runtime_error("'" + file + "': cannot write attribute " + name);
}

void write_column(hid_t group, const Column& c, size_t rows, const std::string& file) {
  const std::string where = "'" + file + "': column " + c.name;
  const hsize_t dims[1] = {rows};
  Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose, where + ": dataspace");
  Handle props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, where + ": properties");
  if (rows > 0) {  // chunked + deflate: a recording's columns compress well (slow-changing signals)
    const hsize_t chunk[1] = {std::min<hsize_t>(rows, 16384)};
    H5Pset_chunk(props.id, 1, chunk);
    H5Pset_shuffle(props.id);
    H5Pset_deflate(props.id, 4);
  }
  hid_t file_type, memory_type;
  Handle string_type(utf8_string_type(), H5Tclose, "HDF5 string type");
  const void* data = nullptr;
  std::vector<const char*> strings;
  switch (c.kind) {
    case Column::Kind::Real: file_type = H5T_IEEE_F64LE, memory_type = H5T_NATIVE_DOUBLE, data = c.real.data(); break;
    case Column::Kind::Integer:
      file_type = H5T_STD_I64LE, memory_type = H5T_NATIVE_INT64, data = c.integer.data();
      break;
    default:
      for (const auto& s : c.text) strings.push_back(s.c_str());
      file_type = memory_type = string_type.id, data = strings.data();
  }
  Handle d(H5Dcreate2(group, c.name.c_str(), file_type, space.id, H5P_DEFAULT, props.id, H5P_DEFAULT), H5Dclose,
           where + ": cannot create the dataset");
  if (rows > 0 && H5Dwrite(d.id, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw std::runtime_error(where + ": cannot write the dataset");
  string_attribute(d.id, "unit", c.unit, file);
  string_attribute(d.id, "description", c.description, file);
}

}  // namespace

bool have_hdf5() { return true; }

void write_hdf5(const Export& e, const std::string& file) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors come back as exceptions naming the file
  Handle f(H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose,
           "cannot create the HDF5 file '" + file + "' (is its folder writable?)");
  for (const auto& [key, value] : e.metadata.items()) {
    if (key == "channels") continue;  // in the groups' own attributes (and metadata_json)
    string_attribute(f.id, key.c_str(), value.is_string() ? value.get<std::string>() : value.dump(), file);
  }
  string_attribute(f.id, "metadata_json", e.metadata.dump(2), file);
  for (const Table& t : e.tables) {
    Handle g(H5Gcreate2(f.id, t.channel.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
             "'" + file + "': cannot create group " + t.channel);
    string_attribute(g.id, "channel", t.channel, file);
    string_attribute(g.id, "type", t.type, file);
    int_attribute(g.id, "rows", static_cast<int64_t>(t.rows), file);
    int_attribute(g.id, "malformed", t.malformed, file);
    if (t.malformed) string_attribute(g.id, "malformed_note", t.malformed_note, file);
    if (t.skipped) {
      int_attribute(g.id, "skipped", t.skipped, file);
      string_attribute(g.id, "note", t.note, file);
    }
    std::vector<std::string> names;
    for (const Column& c : t.columns) names.push_back(c.name);
    strings_attribute(g.id, "columns", names, file);
    for (const Column& c : t.columns) write_column(g.id, c, t.rows, file);
  }
  if (H5Fflush(f.id, H5F_SCOPE_GLOBAL) < 0) throw std::runtime_error("cannot write '" + file + "'");
}
#endif

}  // namespace torquelab::cli
