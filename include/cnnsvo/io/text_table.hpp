#pragma once
// Whitespace/comma separated numeric text files (trajectories, times, calibration), read with
// file:line error messages. '#' starts a comment; blank lines are skipped.
#include <cstddef>
#include <istream>
#include <string>
#include <vector>

namespace cnnsvo::io {

struct TextRow {
  int line = 0;                 // 1-based line number in the file
  std::vector<double> values;   // parsed numbers, all finite
  std::vector<std::string> tokens;  // the raw fields (to tell integers from reals)
};

struct TextTable {
  std::string path;
  std::vector<TextRow> rows;
  std::vector<std::string> header;  // column names of a CSV header line, if present
};

// std::getline for the text files of a dataset, bounded: a line longer than `max_chars` throws
// InputError(path, "line length", ...). A file with no newline (a binary file, /dev/zero) would
// otherwise be read into one string until memory runs out. A trailing '\r' is kept.
constexpr std::size_t kMaxTextLineChars = std::size_t(1) << 20;
bool readTextLine(std::istream& in, std::string& line, const std::string& path,
                  std::size_t max_chars = kMaxTextLineChars);

// Reads every data row. Throws InputError("path:line", "column N", ...) on a field that is not
// a finite number. With `csv_header` a first line that does not parse as numbers is taken as
// the header. An empty file (no data row) is an error.
TextTable readTextTable(const std::string& path, bool csv_header = false);

// Checks that every row has `columns` values; throws InputError naming the first bad line.
void requireColumns(const TextTable& table, size_t columns, const std::string& what);

// Reads a one-column times file (KITTI times.txt); the times must increase line by line.
std::vector<double> readTimes(const std::string& path);

// Frame times come in the order the camera took them: a time at or before the previous one
// (a sorted-wrong or duplicated list) throws InputError(where, "timestamp", ...). `where` is
// the file and line.
void requireLaterTime(double previous, double time, const std::string& where);

}  // namespace cnnsvo::io
