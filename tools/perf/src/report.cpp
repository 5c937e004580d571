#include "report.hpp"

#include <cmath>
#include <cstdio>

namespace trocar::perf {
namespace {

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\t':
        o += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x",
                        static_cast<unsigned>(static_cast<unsigned char>(c)));
          o += buf;
        } else {
          o += c;
        }
    }
  }
  return o + "\"";
}

std::string json_number(std::optional<double> v) {
  if (!v || !std::isfinite(*v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", *v);
  return buf;
}

// Markdown cells must not contain a bare '|'.
std::string cell(const std::string& s) {
  std::string o;
  for (const char c : s) {
    if (c == '|')
      o += "\\|";
    else if (c == '\n')
      o += ' ';
    else
      o += c;
  }
  return o;
}

}  // namespace

std::string format_number(std::optional<double> v, int digits) {
  if (!v || !std::isfinite(*v)) return "—";
  const double a = std::fabs(*v);
  char buf[64];
  if (a != 0.0 && (a >= 1e7 || a < 1e-3)) {
    std::snprintf(buf, sizeof buf, "%.*e", digits - 1, *v);
  } else if (a >= std::pow(10.0, digits)) {
    std::snprintf(buf, sizeof buf, "%.0f", *v);
  } else {
    std::snprintf(buf, sizeof buf, "%.*g", digits, *v);
  }
  return buf;
}

void print_markdown(std::ostream& out, const RunInfo& info, const std::vector<Row>& rows) {
  out << "trocar-perf" << (info.short_mode ? " (--short: CI smoke run, figures are rough)" : "")
      << "\n\n";
  out << "- command: `" << info.command << "`\n";
  out << "- date: " << info.date_utc << "; wall time " << format_number(info.wall_s) << " s\n";
  out << "- machine: " << info.machine << "\n";
  out << "- load average (1/5/15 min) before: " << info.load_before
      << "; after: " << info.load_after << "\n\n";
  std::string group;
  for (const Row& r : rows) {
    if (r.group != group) {
      group = r.group;
      out << "\n**" << group << "**\n\n";
      out << "| metric | figure | limit (same run) | ratio | target (goal) | note |\n";
      out << "|---|---|---|---|---|---|\n";
    }
    std::string fig;
    if (!r.not_measured.empty()) {
      fig = "not measured: " + r.not_measured;
    } else {
      fig = format_number(r.figure) + (r.unit.empty() ? "" : " " + r.unit);
    }
    std::string lim = r.limit ? format_number(r.limit) + (r.unit.empty() ? "" : " " + r.unit) : "";
    if (!r.limit_text.empty()) lim += (lim.empty() ? "" : " — ") + r.limit_text;
    if (lim.empty()) lim = "—";
    out << "| " << cell(r.metric) << " | " << cell(fig) << " | " << cell(lim) << " | "
        << (r.ratio ? format_number(r.ratio) + "×" : "—") << " | "
        << cell(r.target.empty() ? "—" : r.target) << " | " << cell(r.note) << " |\n";
  }
}

void print_json(std::ostream& out, const RunInfo& info, const std::vector<Row>& rows) {
  out << "{\n  \"tool\": \"trocar-perf\",\n";
  out << "  \"short\": " << (info.short_mode ? "true" : "false") << ",\n";
  out << "  \"command\": " << json_string(info.command) << ",\n";
  out << "  \"date_utc\": " << json_string(info.date_utc) << ",\n";
  out << "  \"machine\": " << json_string(info.machine) << ",\n";
  out << "  \"load_before\": " << json_string(info.load_before) << ",\n";
  out << "  \"load_after\": " << json_string(info.load_after) << ",\n";
  out << "  \"wall_s\": " << json_number(info.wall_s) << ",\n";
  out << "  \"rows\": [";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    out << (i == 0 ? "\n" : ",\n") << "    {\"id\": " << json_string(r.id)
        << ", \"group\": " << json_string(r.group) << ", \"metric\": " << json_string(r.metric)
        << ", \"figure\": " << json_number(r.not_measured.empty() ? r.figure : std::nullopt)
        << ", \"unit\": " << json_string(r.unit) << ", \"limit\": " << json_number(r.limit)
        << ", \"limit_text\": " << json_string(r.limit_text)
        << ", \"ratio\": " << json_number(r.ratio) << ", \"target\": " << json_string(r.target)
        << ", \"not_measured\": "
        << (r.not_measured.empty() ? std::string("null") : json_string(r.not_measured))
        << ", \"note\": " << json_string(r.note) << "}";
  }
  out << "\n  ]\n}\n";
}

}  // namespace trocar::perf
