#include "cnnsvo/io/text_table.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "cnnsvo/error.hpp"

namespace cnnsvo::io {

bool readTextLine(std::istream& in, std::string& line, const std::string& path, std::size_t max_chars) {
  line.clear();
  std::streambuf* buffer = in.rdbuf();
  if (!in.good() || !buffer) {
    in.setstate(std::ios::failbit);
    return false;
  }
  for (;;) {
    const int c = buffer->sbumpc();
    if (c == std::char_traits<char>::eof()) {
      in.setstate(line.empty() ? std::ios::eofbit | std::ios::failbit : std::ios::eofbit);
      return !line.empty();
    }
    if (c == '\n') return true;
    if (line.size() == max_chars)
      throw InputError(path, "line length", "a text file, lines of at most " + std::to_string(max_chars) +
                                                " characters (is it a binary file?)");
    line.push_back(char(c));
  }
}

namespace {
std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> fields;
  std::string current;
  for (char c : line) {
    if (c == ' ' || c == '\t' || c == ',' || c == '\r') {
      if (!current.empty()) fields.push_back(std::move(current));
      current.clear();
    } else {
      current += c;
    }
  }
  if (!current.empty()) fields.push_back(std::move(current));
  return fields;
}

// A whole token that is a finite-magnitude number; one too small for a normal double (1e-310,
// ERANGE too) is kept as strtod rounds it, one too large is refused.
bool parseNumber(const std::string& token, double& value) {
  errno = 0;
  char* end = nullptr;
  value = std::strtod(token.c_str(), &end);
  const bool overflow = errno == ERANGE && std::isinf(value);
  return end == token.c_str() + token.size() && !overflow;
}
}  // namespace

TextTable readTextTable(const std::string& path, bool csv_header) {
  refuseFolder(path, "", "a readable file");
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "a readable file");
  TextTable table;
  table.path = path;
  std::string line;
  int line_no = 0;
  while (readTextLine(in, line, path)) {
    ++line_no;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    auto fields = splitFields(line);
    if (fields.empty()) continue;
    TextRow row;
    row.line = line_no;
    row.values.reserve(fields.size());
    for (size_t c = 0; c < fields.size(); ++c) {
      double v = 0;
      if (!parseNumber(fields[c], v)) {
        if (csv_header && table.rows.empty() && table.header.empty()) {
          table.header = fields;
          row.values.clear();
          break;
        }
        throw InputError(path + ":" + std::to_string(line_no), "column " + std::to_string(c + 1),
                         "a number, found '" + fields[c] + "'");
      }
      if (!std::isfinite(v))
        throw InputError(path + ":" + std::to_string(line_no), "column " + std::to_string(c + 1),
                         "a finite number, found '" + fields[c] + "'");
      row.values.push_back(v);
    }
    if (row.values.empty()) continue;  // the header line
    row.tokens = std::move(fields);
    table.rows.push_back(std::move(row));
  }
  if (table.rows.empty()) throw InputError(path, "", "at least one data line (file is empty)");
  return table;
}

void requireColumns(const TextTable& table, size_t columns, const std::string& what) {
  for (const auto& row : table.rows)
    if (row.values.size() != columns)
      throw InputError(table.path + ":" + std::to_string(row.line), what,
                       std::to_string(columns) + " numbers per line, found " +
                           std::to_string(row.values.size()));
}

std::vector<double> readTimes(const std::string& path) {
  const TextTable table = readTextTable(path);
  requireColumns(table, 1, "timestamp");
  std::vector<double> times;
  times.reserve(table.rows.size());
  for (const auto& row : table.rows) {
    if (!times.empty()) requireLaterTime(times.back(), row.values[0], path + ":" + std::to_string(row.line));
    times.push_back(row.values[0]);
  }
  return times;
}

void requireLaterTime(double previous, double time, const std::string& where) {
  if (time > previous) return;
  std::ostringstream expected;
  expected << std::setprecision(16) << "a time after the previous line's " << previous << ", found " << time;
  throw InputError(where, "timestamp", expected.str());
}

}  // namespace cnnsvo::io
