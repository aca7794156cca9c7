// Writers of `torquelab export` (the tables: export_tables.h).
//
// CSV:  DIR/STEM/<CHANNEL>.csv, one per table: a header row of the column names, then one row
//       per message; numbers with 17 significant digits (they read back to the same double),
//       NaN as an empty field, text quoted when it holds a comma, quote or line break. The units
//       and descriptions of every column, and the run's metadata, in DIR/STEM/metadata.json.
// HDF5: DIR/STEM.h5. The root's attributes are the metadata (strings; lists and objects as JSON
//       text), and `metadata_json` the whole of it as metadata.json has it. One group per table
//       (/ARM_JOINT_STATE, ...) with attributes channel, type, rows, malformed, columns (the
//       names in table order, as a string array), and one 1-D dataset per column — float64,
//       int64 or variable-length UTF-8 strings — with attributes unit and description.
//       In Python: pandas.DataFrame({c: g[c][()] for c in g.attrs['columns']}).
#pragma once

#include <string>

#include "torquelab/export_tables.h"

namespace torquelab::cli {

/// Writes the CSV export into `dir` (created). Returns the files written, one per line.
std::string write_csv(const Export& e, const std::string& dir);

/// Whether this build has HDF5 (libhdf5-dev found at configure time).
bool have_hdf5();
/// Writes the HDF5 export into `file`, replacing it. Throws std::runtime_error naming the file
/// (or that this build has no HDF5).
void write_hdf5(const Export& e, const std::string& file);

}  // namespace torquelab::cli
