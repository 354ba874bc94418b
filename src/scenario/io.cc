// Scenario files: a strict YAML schema over yaml-cpp, and an exact hand-rolled writer.
//
// Reading walks the yaml-cpp node tree with a `Value` (node + dotted field path + mark) and a
// `MapReader` that rejects unknown and duplicate keys up front, so every error can name the
// file, the line, the column and the field. Writing builds the text directly (rather than
// through YAML::Emitter) so that the layout is stable and every double is written in its
// shortest exact form (std::to_chars), which std::from_chars reads back bit-identically.
#include "occplan/scenario/io.h"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <utility>

#include "occplan/scenario/layout.h"
#include "occplan/scene/atomic_file.h"

namespace occplan {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------------
// Error reporting.

std::string Where(const std::string& source, const YAML::Mark& mark) {
  if (mark.is_null() || mark.line < 0) return source;
  return source + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
}

[[noreturn]] void FailAt(const std::string& source, const YAML::Mark& mark,
                         const std::string& field, const std::string& what) {
  std::string message = Where(source, mark) + ": ";
  if (!field.empty()) message += field + ": ";
  throw ScenarioFileError(message + what);
}

/// A short, printable rendering of a scalar for error messages.
std::string Quoted(const std::string& text) {
  std::string out;
  for (char c : text.substr(0, 40)) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  if (text.size() > 40) out += "...";
  return "'" + out + "'";
}

bool IsQuotedScalar(const YAML::Node& node) {
  return node.IsScalar() && node.Tag() == "!";
}

/// What a node is, for "expected X, got Y".
std::string Describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Scalar:
      return IsQuotedScalar(node) ? "the quoted string " + Quoted(node.Scalar())
                                  : Quoted(node.Scalar());
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Map:
      return "a mapping";
    default:
      return "nothing";
  }
}

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Scalars: YAML 1.2 core-schema numbers and booleans, parsed locale-independently.

/// Parses a YAML 1.2 float or integer ("1", "-0.5", ".5", "1e-300", ".inf", "-.inf", ".nan").
/// Returns false when `text` is not a number; `out_of_range` is set for finite text beyond a
/// double's range.
bool ParseYamlNumber(const std::string& text, double* out, bool* out_of_range) {
  *out_of_range = false;
  std::size_t i = 0;
  bool negative = false;
  if (i < text.size() && (text[i] == '+' || text[i] == '-')) negative = text[i++] == '-';
  const std::string rest = text.substr(i);
  if (rest == ".inf" || rest == ".Inf" || rest == ".INF") {
    *out = negative ? -std::numeric_limits<double>::infinity()
                    : std::numeric_limits<double>::infinity();
    return true;
  }
  if (text == ".nan" || text == ".NaN" || text == ".NAN") {
    *out = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  const auto digit = [&](std::size_t k) {
    return k < text.size() && text[k] >= '0' && text[k] <= '9';
  };
  std::size_t mantissa_digits = 0;
  while (digit(i)) ++i, ++mantissa_digits;
  if (i < text.size() && text[i] == '.') {
    ++i;
    while (digit(i)) ++i, ++mantissa_digits;
  }
  if (mantissa_digits == 0) return false;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    if (!digit(i)) return false;
    while (digit(i)) ++i;
  }
  if (i != text.size()) return false;
  const char* begin = text.data() + (text[0] == '+' ? 1 : 0);
  const char* end = text.data() + text.size();
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(begin, end, value, std::chars_format::general);
  if (ec == std::errc::result_out_of_range) {
    *out_of_range = true;
    return false;
  }
  if (ec != std::errc() || ptr != end) return false;
  *out = value;
  return true;
}

/// Shortest decimal text that reads back as exactly `v` (v finite).
std::string ExactDouble(double v) {
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  if (ec != std::errc()) throw std::logic_error("to_chars failed");
  return std::string(buf, ptr);
}

// ---------------------------------------------------------------------------------------------
// Reading: a node with its path and position, and a strict mapping reader.

struct Value {
  const std::string* source = nullptr;
  YAML::Node node;
  std::string path;  ///< Dotted field path for messages, e.g. "agents[2].speed_mps".
  YAML::Mark mark;   ///< Where the value (or, for a null value, its key) starts.

  [[noreturn]] void Fail(const std::string& what) const { FailAt(*source, mark, path, what); }
  std::string Child(const std::string& key) const { return path.empty() ? key : path + "." + key; }
};

/// Best position of a node: its own mark, or `fallback` when it has none (empty values).
YAML::Mark MarkOf(const YAML::Node& node, const YAML::Mark& fallback) {
  if (node.IsNull() || node.Mark().is_null()) return fallback;
  return node.Mark();
}

std::vector<Value> Items(const Value& v) {
  if (!v.node.IsSequence()) v.Fail("expected a list, got " + Describe(v.node));
  std::vector<Value> items;
  std::size_t i = 0;
  for (auto it = v.node.begin(); it != v.node.end(); ++it, ++i) {
    const YAML::Node item = *it;
    items.push_back({v.source, item, v.path + "[" + std::to_string(i) + "]", MarkOf(item, v.mark)});
  }
  return items;
}

/// Positions of a mapping and of its values, for errors found after parsing.
struct EntryMarks {
  YAML::Mark mark;                         ///< Start of the entry.
  std::map<std::string, YAML::Mark> keys;  ///< Start of each of its values, by key.
};

class MapReader {
 public:
  MapReader(const Value& v, std::vector<std::string> allowed)
      : self_(v), allowed_(std::move(allowed)) {
    if (!v.node.IsMap())
      v.Fail("expected a mapping (keys: " + Join(allowed_) + "), got " + Describe(v.node));
    for (auto it = v.node.begin(); it != v.node.end(); ++it) {
      const YAML::Node key_node = it->first;
      const YAML::Node value_node = it->second;
      if (!key_node.IsScalar())
        FailAt(*v.source, MarkOf(key_node, v.mark), v.path,
               "a key must be a plain name, got " + Describe(key_node));
      const std::string key = key_node.Scalar();
      const YAML::Mark key_mark = MarkOf(key_node, v.mark);
      Value child{v.source, value_node, v.Child(key), MarkOf(value_node, key_mark)};
      if (std::find(allowed_.begin(), allowed_.end(), key) == allowed_.end())
        FailAt(*v.source, key_mark, child.path, "unknown key; allowed here: " + Join(allowed_));
      for (const auto& e : entries_)
        if (e.key == key)
          FailAt(*v.source, key_mark, child.path,
                 "duplicate key (first given at line " + std::to_string(e.key_mark.line + 1) + ")");
      entries_.push_back({key, key_mark, std::move(child)});
    }
  }

  const Value* Find(const std::string& key) const {
    for (const auto& e : entries_)
      if (e.key == key) return &e.value;
    return nullptr;
  }
  const Value& Require(const std::string& key) const {
    if (const Value* v = Find(key)) return *v;
    FailAt(*self_.source, self_.mark, self_.Child(key), "missing (required)");
  }
  /// The position of a key (for errors about the key itself rather than its value).
  YAML::Mark KeyMark(const std::string& key) const {
    for (const auto& e : entries_)
      if (e.key == key) return e.key_mark;
    return self_.mark;
  }
  EntryMarks Marks() const {
    EntryMarks marks{self_.mark, {}};
    for (const auto& e : entries_) marks.keys[e.key] = e.value.mark;
    return marks;
  }
  std::vector<std::string> Keys() const {
    std::vector<std::string> keys;
    for (const auto& e : entries_) keys.push_back(e.key);
    return keys;
  }
  const Value& self() const { return self_; }

 private:
  struct Entry {
    std::string key;
    YAML::Mark key_mark;
    Value value;
  };
  Value self_;
  std::vector<std::string> allowed_;
  std::vector<Entry> entries_;
};

enum class Infinity { kForbidden, kPositiveAllowed };

double AsDouble(const Value& v, Infinity infinity = Infinity::kForbidden) {
  if (!v.node.IsScalar() || IsQuotedScalar(v.node))
    v.Fail("expected a number, got " + Describe(v.node));
  double d = 0.0;
  bool out_of_range = false;
  if (!ParseYamlNumber(v.node.Scalar(), &d, &out_of_range))
    v.Fail(out_of_range ? "number " + Quoted(v.node.Scalar()) + " is out of a double's range"
                        : "expected a number, got " + Describe(v.node));
  if (std::isnan(d)) v.Fail("must be a finite number, got " + Quoted(v.node.Scalar()));
  if (std::isinf(d) && !(infinity == Infinity::kPositiveAllowed && d > 0))
    v.Fail(std::string(infinity == Infinity::kPositiveAllowed ? "must be finite or .inf"
                                                              : "must be a finite number") +
           ", got " + Quoted(v.node.Scalar()));
  return d;
}

double Positive(const Value& v) {
  const double d = AsDouble(v);
  if (!(d > 0.0)) v.Fail("must be > 0, got " + v.node.Scalar());
  return d;
}
double NonNegative(const Value& v, Infinity infinity = Infinity::kForbidden) {
  const double d = AsDouble(v, infinity);
  if (d < 0.0) v.Fail("must be >= 0, got " + v.node.Scalar());
  return d;
}

std::int64_t AsInt64(const Value& v) {
  if (!v.node.IsScalar() || IsQuotedScalar(v.node))
    v.Fail("expected an integer, got " + Describe(v.node));
  const std::string& s = v.node.Scalar();
  std::size_t i = (!s.empty() && (s[0] == '+' || s[0] == '-')) ? 1 : 0;
  if (i == s.size() ||
      !std::all_of(s.begin() + i, s.end(), [](char c) { return c >= '0' && c <= '9'; }))
    v.Fail("expected an integer, got " + Describe(v.node));
  std::int64_t value = 0;
  const char* begin = s.data() + (s[0] == '+' ? 1 : 0);
  const auto [ptr, ec] = std::from_chars(begin, s.data() + s.size(), value);
  if (ec != std::errc() || ptr != s.data() + s.size())
    v.Fail("integer " + Quoted(s) + " is out of range");
  return value;
}

int AsInt(const Value& v, int min_value, int max_value) {
  const std::int64_t value = AsInt64(v);
  if (value < min_value || value > max_value)
    v.Fail("must be in [" + std::to_string(min_value) + ", " + std::to_string(max_value) +
           "], got " + std::to_string(value));
  return static_cast<int>(value);
}

bool AsBool(const Value& v) {
  if (v.node.IsScalar() && !IsQuotedScalar(v.node)) {
    const std::string& s = v.node.Scalar();
    if (s == "true" || s == "True" || s == "TRUE") return true;
    if (s == "false" || s == "False" || s == "FALSE") return false;
  }
  v.Fail("expected true or false, got " + Describe(v.node));
}

std::string AsString(const Value& v) {
  if (!v.node.IsScalar()) v.Fail("expected text, got " + Describe(v.node));
  return v.node.Scalar();
}

Vec2 AsVec2(const Value& v) {
  if (!v.node.IsSequence() || v.node.size() != 2)
    v.Fail("expected a point [x, y], got " +
           (v.node.IsSequence() ? "a list of " + std::to_string(v.node.size()) + " items"
                                : Describe(v.node)));
  const std::vector<Value> xy = Items(v);
  return {AsDouble(xy[0]), AsDouble(xy[1])};
}

std::vector<Vec2> AsPoints(const Value& v) {
  std::vector<Vec2> points;
  for (const Value& item : Items(v)) points.push_back(AsVec2(item));
  return points;
}

// ---------------------------------------------------------------------------------------------
// The document: one YAML document whose top level is a mapping.

/// Rejects text yaml-cpp would misread (NUL bytes switch it to UTF-16/32 detection) or that is
/// not UTF-8, pointing at the first bad byte.
void CheckText(const std::string& text, const std::string& source) {
  int line = 0, column = 0;
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    YAML::Mark mark;
    mark.line = line;
    mark.column = column;
    std::size_t length = 1;
    if (c == 0) {
      FailAt(source, mark, "", "not a text file (NUL byte)");
    } else if (c >= 0x80) {
      length = (c & 0xE0) == 0xC0 ? 2 : (c & 0xF0) == 0xE0 ? 3 : (c & 0xF8) == 0xF0 ? 4 : 0;
      bool ok = length != 0 && c >= 0xC2 && c <= 0xF4 && i + length <= text.size();
      for (std::size_t k = 1; ok && k < length; ++k)
        ok = (static_cast<unsigned char>(text[i + k]) & 0xC0) == 0x80;
      if (!ok)
        FailAt(source, mark, "", "not UTF-8 text (bad byte " + Quoted(text.substr(i, 1)) + ")");
    }
    if (c == '\n') {
      ++line;
      column = 0;
    } else {
      ++column;
    }
    i += length;
  }
}

/// Where each document of a YAML stream starts, from the parser's events (no nodes are built).
class DocumentMarks : public YAML::EventHandler {
 public:
  struct Document {
    YAML::Mark start;                ///< The document's first token.
    std::optional<YAML::Mark> node;  ///< Its first node.
    bool null_only = true;           ///< Nothing but an empty (null) root.
    /// Where the document is best pointed at: its root, or its start when it is empty.
    YAML::Mark Where() const { return null_only || !node ? start : *node; }
  };
  std::vector<Document> documents;

  void OnDocumentStart(const YAML::Mark& mark) override {
    documents.emplace_back();
    documents.back().start = mark;
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t) override { Node(mark, true); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { Node(mark, false); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                const std::string&) override {
    Node(mark, false);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    Node(mark, false);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    Node(mark, false);
  }
  void OnMapEnd() override {}

 private:
  void Node(const YAML::Mark& mark, bool null) {
    Document& d = documents.back();
    if (!d.node) d.node = mark;
    d.null_only = d.null_only && null;
  }
};

/// The documents of `text`, stopping where the parser stops reading: yaml-cpp 0.7 hands out an
/// empty document for a token that cannot start a node (a ',' outside a flow collection,
/// e.g. ",a") without consuming it, so YAML::LoadAll never returns on such text (yaml-cpp issue
/// #1040, memory growing until the process is killed). Such a token is a syntax error here.
std::vector<DocumentMarks::Document> ScanDocuments(const std::string& text,
                                                   const std::string& source) {
  std::istringstream in(text);
  YAML::Parser parser(in);
  DocumentMarks marks;
  while (parser.HandleNextDocument(marks)) {
    const auto& d = marks.documents;
    // A document that starts where the previous one started: nothing was consumed.
    if (d.size() >= 2 && d.back().start.pos == d[d.size() - 2].start.pos) {
      const YAML::Mark at = d.back().start;
      const bool inside = at.pos >= 0 && static_cast<std::size_t>(at.pos) < text.size();
      const std::string token = inside ? text.substr(static_cast<std::size_t>(at.pos), 1) : "";
      FailAt(source, at, "",
             "YAML syntax error: unexpected " + (token.empty() ? "token" : Quoted(token)));
    }
  }
  return marks.documents;
}

Value LoadRoot(const std::string& text, const std::string* source) {
  CheckText(text, *source);
  std::vector<DocumentMarks::Document> documents;
  YAML::Node document;
  try {
    documents = ScanDocuments(text, *source);
    // One document (checked below): YAML::Load reads the first one only.
    if (documents.size() == 1) document = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    FailAt(*source, e.mark, "", "YAML syntax error: " + e.msg);
  } catch (const ScenarioFileError&) {
    throw;
  } catch (const std::exception& e) {
    FailAt(*source, YAML::Mark::null_mark(), "", std::string("YAML error: ") + e.what());
  }
  YAML::Mark start;
  start.line = 0;
  start.column = 0;
  if (documents.empty() || (documents.size() == 1 && document.IsNull()))
    FailAt(*source, start, "",
           "the file is empty (expected a scenario spec or a 'scene:' document)");
  if (documents.size() > 1)
    FailAt(*source, documents[1].Where(), "",
           "holds " + std::to_string(documents.size()) + " YAML documents; expected one");
  Value root{source, document, "", MarkOf(document, start)};
  if (!root.node.IsMap()) root.Fail("the top level must be a mapping, got " + Describe(root.node));
  return root;
}

bool RootIsScene(const Value& root) {
  for (auto it = root.node.begin(); it != root.node.end(); ++it) {
    const YAML::Node key = it->first;
    if (key.IsScalar() && key.Scalar() == "scene") return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Scenario spec.

/// Positions of the spec's entries, for errors found after parsing (by the compiler).
struct SpecMarks {
  YAML::Mark root;
  EntryMarks layout, ego;
  std::vector<EntryMarks> obstacles, agents;
};

double ReadHeading(const MapReader& m) {
  const Value* rad = m.Find("heading_rad");
  const Value* deg = m.Find("heading_deg");
  if (rad && deg) deg->Fail("give heading_rad or heading_deg, not both");
  if (rad) return AsDouble(*rad);
  if (deg) return AsDouble(*deg) * (kPi / 180.0);
  return 0.0;
}

LayoutSpec ReadLayout(const Value& v, EntryMarks* marks) {
  const MapReader m(
      v, {"kind", "lanes_per_direction", "lane_width_m", "parking_lanes", "parking_lane_width_m",
          "sidewalk_width_m", "arm_length_m", "speed_limit_mps", "buildings", "building_setback_m",
          "building_depth_m", "crosswalks", "parking_rows", "spaces_per_row", "space_width_m",
          "space_length_m", "aisle_width_m"});
  *marks = m.Marks();
  LayoutSpec s;
  const Value& kind = m.Require("kind");
  try {
    s.kind = ParseLayoutKind(AsString(kind));
  } catch (const std::invalid_argument& e) {
    kind.Fail(e.what());
  }
  if (auto* x = m.Find("lanes_per_direction")) s.lanes_per_direction = AsInt(*x, 1, 4);
  if (auto* x = m.Find("lane_width_m")) s.lane_width_m = Positive(*x);
  if (auto* x = m.Find("parking_lanes")) s.parking_lanes = AsBool(*x);
  if (auto* x = m.Find("parking_lane_width_m")) s.parking_lane_width_m = Positive(*x);
  if (auto* x = m.Find("sidewalk_width_m")) s.sidewalk_width_m = Positive(*x);
  if (auto* x = m.Find("arm_length_m")) s.arm_length_m = Positive(*x);
  if (auto* x = m.Find("speed_limit_mps")) s.speed_limit_mps = Positive(*x);
  if (auto* x = m.Find("buildings")) s.buildings = AsBool(*x);
  if (auto* x = m.Find("building_setback_m")) s.building_setback_m = NonNegative(*x);
  if (auto* x = m.Find("building_depth_m")) s.building_depth_m = Positive(*x);
  if (auto* x = m.Find("crosswalks")) s.crosswalks = AsBool(*x);
  if (auto* x = m.Find("parking_rows")) s.parking_rows = AsInt(*x, 1, 100);
  if (auto* x = m.Find("spaces_per_row")) s.spaces_per_row = AsInt(*x, 1, 1000);
  if (auto* x = m.Find("space_width_m")) s.space_width_m = Positive(*x);
  if (auto* x = m.Find("space_length_m")) s.space_length_m = Positive(*x);
  if (auto* x = m.Find("aisle_width_m")) s.aisle_width_m = Positive(*x);
  return s;
}

ObstacleSpec ReadObstacle(const Value& v, EntryMarks* marks) {
  const MapReader m(v, {"name", "center", "heading_rad", "heading_deg", "length_m", "width_m"});
  *marks = m.Marks();
  ObstacleSpec o;
  o.name = AsString(m.Require("name"));
  o.box.center = AsVec2(m.Require("center"));
  o.box.heading = ReadHeading(m);
  o.box.length = Positive(m.Require("length_m"));
  o.box.width = Positive(m.Require("width_m"));
  return o;
}

RouteSpec ReadRoute(const Value& v) {
  const MapReader m(v, {"lanes", "points"});
  const Value* lanes = m.Find("lanes");
  const Value* points = m.Find("points");
  if (lanes && points) points->Fail("give lanes or points, not both");
  if (!lanes && !points) v.Fail("needs 'lanes' (lane names) or 'points' ([[x, y], ...])");
  RouteSpec r;
  if (lanes) {
    for (const Value& item : Items(*lanes)) r.lanes.push_back(AsString(item));
    if (r.lanes.empty()) lanes->Fail("must name at least one lane");
  } else {
    r.points = AsPoints(*points);
    if (r.points.size() < 2)
      points->Fail("needs at least 2 points, got " + std::to_string(r.points.size()));
  }
  return r;
}

std::vector<StopSpec> ReadStops(const Value& v) {
  std::vector<StopSpec> stops;
  for (const Value& item : Items(v)) {
    const MapReader m(item, {"at_s", "duration_s"});
    StopSpec s;
    const Value& at = m.Require("at_s");
    s.at_s = NonNegative(at);
    s.duration_s = NonNegative(m.Require("duration_s"), Infinity::kPositiveAllowed);
    if (!stops.empty() && !(s.at_s > stops.back().at_s))
      at.Fail("stops must be in increasing at_s (previous stop at " +
              ExactDouble(stops.back().at_s) + " m)");
    stops.push_back(s);
  }
  return stops;
}

IdmParams ReadIdm(const Value& v) {
  const MapReader m(
      v, {"time_headway_s", "min_gap_m", "max_accel_mps2", "comfort_decel_mps2", "exponent"});
  IdmParams p;
  if (auto* x = m.Find("time_headway_s")) p.time_headway_s = NonNegative(*x);
  if (auto* x = m.Find("min_gap_m")) p.min_gap_m = NonNegative(*x);
  if (auto* x = m.Find("max_accel_mps2")) p.max_accel_mps2 = Positive(*x);
  if (auto* x = m.Find("comfort_decel_mps2")) p.comfort_decel_mps2 = Positive(*x);
  if (auto* x = m.Find("exponent")) p.exponent = Positive(*x);
  return p;
}

EgoSpec ReadEgo(const Value& v, EntryMarks* marks) {
  const MapReader m(v, {"id", "length_m", "width_m", "route", "start_s", "speed_mps", "goal_s",
                        "goal_tolerance_m", "stops"});
  *marks = m.Marks();
  EgoSpec e;
  if (auto* x = m.Find("id")) e.id = AsInt64(*x);
  if (auto* x = m.Find("length_m")) e.length_m = Positive(*x);
  if (auto* x = m.Find("width_m")) e.width_m = Positive(*x);
  e.route = ReadRoute(m.Require("route"));
  if (auto* x = m.Find("start_s")) e.start_s = NonNegative(*x);
  if (auto* x = m.Find("speed_mps")) e.speed_mps = Positive(*x);
  if (auto* x = m.Find("goal_s")) e.goal_s = AsDouble(*x);
  if (auto* x = m.Find("goal_tolerance_m")) e.goal_tolerance_m = Positive(*x);
  if (auto* x = m.Find("stops")) e.stops = ReadStops(*x);
  return e;
}

/// Which agent keys each behaviour uses (beyond id, type, behavior, length_m, width_m).
const std::vector<std::string>& BehaviorKeys(BehaviorKind kind) {
  static const std::vector<std::string> parked = {"pose"};
  static const std::vector<std::string> drive = {"route",        "start_s", "speed_mps",
                                                 "start_time_s", "stops",   "idm"};
  static const std::vector<std::string> walk = {"route", "start_s", "speed_mps", "start_time_s",
                                                "stops"};
  return kind == BehaviorKind::kParked ? parked : kind == BehaviorKind::kDriveRoute ? drive : walk;
}

AgentSpec ReadAgent(const Value& v, Value* id_value, EntryMarks* marks) {
  const MapReader m(v, {"id", "type", "behavior", "length_m", "width_m", "pose", "route", "start_s",
                        "speed_mps", "start_time_s", "stops", "idm"});
  *marks = m.Marks();
  AgentSpec a;
  *id_value = m.Require("id");
  a.id = AsInt64(*id_value);
  const Value& type = m.Require("type");
  try {
    a.type = ParseAgentType(AsString(type));
  } catch (const std::invalid_argument& e) {
    type.Fail(e.what());
  }
  const Value& behavior = m.Require("behavior");
  try {
    a.behavior = ParseBehaviorKind(AsString(behavior));
  } catch (const std::invalid_argument& e) {
    behavior.Fail(e.what());
  }
  a.length_m = Positive(m.Require("length_m"));
  a.width_m = Positive(m.Require("width_m"));

  const std::vector<std::string>& used = BehaviorKeys(a.behavior);
  for (const std::string& key : m.Keys()) {
    static const std::vector<std::string> common = {"id", "type", "behavior", "length_m",
                                                    "width_m"};
    if (std::find(common.begin(), common.end(), key) != common.end()) continue;
    if (std::find(used.begin(), used.end(), key) == used.end())
      FailAt(*v.source, m.KeyMark(key), v.Child(key),
             std::string("not used by behavior '") + BehaviorKindName(a.behavior) +
                 "' (its keys: " + Join(used) + ")");
  }

  if (a.behavior == BehaviorKind::kParked) {
    const MapReader pose(m.Require("pose"), {"center", "heading_rad", "heading_deg"});
    a.pose.center = AsVec2(pose.Require("center"));
    a.pose.heading = ReadHeading(pose);
    a.pose.length = a.length_m;
    a.pose.width = a.width_m;
    return a;
  }
  a.route = ReadRoute(m.Require("route"));
  a.speed_mps = Positive(m.Require("speed_mps"));
  if (auto* x = m.Find("start_s")) a.start_s = NonNegative(*x);
  if (auto* x = m.Find("start_time_s")) a.start_time_s = NonNegative(*x);
  if (auto* x = m.Find("stops")) a.stops = ReadStops(*x);
  if (auto* x = m.Find("idm")) a.idm = ReadIdm(*x);
  return a;
}

ExpectationsSpec ReadExpectations(const Value& v) {
  const MapReader m(
      v, {"no_collision", "min_progress_m", "max_time_to_goal_s", "min_clearance_m", "predictors"});
  ExpectationsSpec e;
  if (auto* x = m.Find("no_collision")) e.no_collision = AsBool(*x);
  if (auto* x = m.Find("min_progress_m")) e.min_progress_m = NonNegative(*x);
  if (auto* x = m.Find("max_time_to_goal_s")) e.max_time_to_goal_s = Positive(*x);
  if (auto* x = m.Find("min_clearance_m")) e.min_clearance_m = NonNegative(*x);
  if (auto* x = m.Find("predictors"))
    for (const Value& item : Items(*x)) e.predictors.push_back(AsString(item));
  return e;
}

ScenarioSpec ReadSpec(const Value& root, SpecMarks* marks) {
  const MapReader m(
      root, {"name", "description", "layout", "obstacles", "ego", "agents", "expectations"});
  ScenarioSpec spec;
  marks->root = root.mark;
  const Value& name = m.Require("name");
  spec.name = AsString(name);
  if (spec.name.empty()) name.Fail("must not be empty");
  if (auto* x = m.Find("description")) spec.description = AsString(*x);
  spec.layout = ReadLayout(m.Require("layout"), &marks->layout);
  if (auto* x = m.Find("obstacles")) {
    for (const Value& item : Items(*x)) {
      marks->obstacles.emplace_back();
      spec.obstacles.push_back(ReadObstacle(item, &marks->obstacles.back()));
    }
  }
  spec.ego = ReadEgo(m.Require("ego"), &marks->ego);

  std::map<std::int64_t, std::string> owner_of_id = {{spec.ego.id, "the ego"}};
  if (auto* x = m.Find("agents")) {
    for (const Value& item : Items(*x)) {
      marks->agents.emplace_back();
      Value id_value;
      spec.agents.push_back(ReadAgent(item, &id_value, &marks->agents.back()));
      const auto [it, inserted] = owner_of_id.emplace(
          spec.agents.back().id, item.path + " (line " + std::to_string(item.mark.line + 1) + ")");
      if (!inserted)
        id_value.Fail("id " + std::to_string(spec.agents.back().id) + " is already used by " +
                      it->second);
    }
  }
  if (auto* x = m.Find("expectations")) spec.expectations = ReadExpectations(*x);
  return spec;
}

// ---------------------------------------------------------------------------------------------
// Mapping errors found after parsing (compiler, scene validation) back to a file position.

/// The first integer after `prefix` in `text`, if any.
std::optional<long long> NumberAfter(const std::string& text, const std::string& prefix,
                                     std::size_t* found_at = nullptr) {
  for (std::size_t at = text.find(prefix); at != std::string::npos;
       at = text.find(prefix, at + 1)) {
    std::size_t i = at + prefix.size();
    const bool negative = i < text.size() && text[i] == '-';
    if (negative) ++i;
    if (i >= text.size() || text[i] < '0' || text[i] > '9') continue;
    long long value = 0;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9' && value < 1'000'000'000'000LL)
      value = value * 10 + (text[i++] - '0');
    if (found_at) *found_at = at;
    return negative ? -value : value;
  }
  return std::nullopt;
}

/// Throws for the entry `marks` (field path `field`): at the value of the first of its keys
/// that the message names right after `owner` ("agent 7: start_s is ..."), else at the entry.
[[noreturn]] void FailAtEntry(const std::string& source, const EntryMarks& marks,
                              const std::string& field, const std::string& owner,
                              const std::string& message) {
  for (const auto& [key, mark] : marks.keys)
    for (const char* after : {" ", ".", "["})
      if (message.find(owner + key + after) != std::string::npos)
        FailAt(source, mark, field + "." + key, message);
  FailAt(source, marks.mark, field, message);
}

[[noreturn]] void RethrowCompileError(const std::string& message, const ScenarioSpec& spec,
                                      const SpecMarks& marks, const std::string& source) {
  // The compiler names agents "agent <id>" (and sometimes "(agents[<index>])"), obstacles
  // "obstacle '<name>' (obstacles[<index>])", the ego "ego <id>", layout fields
  // "layout.<field>".
  const auto fail_agent = [&](std::size_t i) {
    const std::string owner =
        message.find("(agents[" + std::to_string(i) + "]): ") != std::string::npos
            ? "(agents[" + std::to_string(i) + "]): "
            : "agent " + std::to_string(spec.agents[i].id) + ": ";
    FailAtEntry(source, marks.agents[i], "agents[" + std::to_string(i) + "]", owner, message);
  };
  if (auto index = NumberAfter(message, "agents[")) {
    if (*index >= 0 && *index < static_cast<long long>(marks.agents.size())) fail_agent(*index);
  }
  if (auto id = NumberAfter(message, "agent ")) {
    for (std::size_t i = 0; i < spec.agents.size() && i < marks.agents.size(); ++i)
      if (spec.agents[i].id == *id) fail_agent(i);
  }
  for (std::size_t i = 0; i < spec.obstacles.size() && i < marks.obstacles.size(); ++i)
    if (message.find("(obstacles[" + std::to_string(i) + "])") != std::string::npos)
      FailAtEntry(source, marks.obstacles[i], "obstacles[" + std::to_string(i) + "]",
                  "(obstacles[" + std::to_string(i) + "]): ", message);
  const std::string ego_owner = "ego " + std::to_string(spec.ego.id);
  if (message.find(ego_owner) != std::string::npos)
    FailAtEntry(source, marks.ego, "ego", ego_owner + ": ", message);
  if (message.find("layout") != std::string::npos)
    FailAtEntry(source, marks.layout, "layout", "layout.", message);
  FailAt(source, marks.root, "", message);
}

/// Positions of an explicit scene's entries, for scene validation errors.
struct SceneMarks {
  YAML::Mark scene, current_index, sdc_index, goal, tracks_to_predict, timestamps;
  std::vector<YAML::Mark> tracks;
  std::vector<std::vector<YAML::Mark>> states;
  std::vector<YAML::Mark> features;
};

[[noreturn]] void RethrowSceneError(const std::string& message, const SceneMarks& marks,
                                    const std::string& source) {
  std::size_t at = 0;
  if (auto track = NumberAfter(message, " track ", &at)) {
    if (*track >= 0 && *track < static_cast<long long>(marks.tracks.size())) {
      const std::string field = "scene.tracks[" + std::to_string(*track) + "]";
      if (auto step = NumberAfter(message.substr(at), " step ")) {
        const auto& states = marks.states[*track];
        if (*step >= 0 && *step < static_cast<long long>(states.size()))
          FailAt(source, states[*step], field + ".states[" + std::to_string(*step) + "]", message);
      }
      FailAt(source, marks.tracks[*track], field, message);
    }
  }
  if (auto feature = NumberAfter(message, "map feature ")) {
    if (*feature >= 0 && *feature < static_cast<long long>(marks.features.size()))
      FailAt(source, marks.features[*feature],
             "scene.map_features[" + std::to_string(*feature) + "]", message);
  }
  if (message.find(" goal") != std::string::npos) FailAt(source, marks.goal, "scene.goal", message);
  if (message.find("tracks_to_predict") != std::string::npos)
    FailAt(source, marks.tracks_to_predict, "scene.tracks_to_predict", message);
  if (message.find("current_index") != std::string::npos)
    FailAt(source, marks.current_index, "scene.current_index", message);
  if (message.find("sdc_index") != std::string::npos)
    FailAt(source, marks.sdc_index, "scene.sdc_index", message);
  if (message.find("time") != std::string::npos)
    FailAt(source, marks.timestamps, "scene.timestamps_s", message);
  FailAt(source, marks.scene, "scene", message);
}

// ---------------------------------------------------------------------------------------------
// Explicit scene.

AgentState ReadState(const Value& v) {
  if (!v.node.IsSequence() || v.node.size() != 8)
    v.Fail("expected [x, y, heading, vx, vy, length, width, valid], got " +
           (v.node.IsSequence() ? "a list of " + std::to_string(v.node.size()) + " items"
                                : Describe(v.node)));
  const std::vector<Value> f = Items(v);
  AgentState s;
  s.x = AsDouble(f[0]);
  s.y = AsDouble(f[1]);
  s.heading = AsDouble(f[2]);
  s.vx = AsDouble(f[3]);
  s.vy = AsDouble(f[4]);
  s.length = AsDouble(f[5]);
  s.width = AsDouble(f[6]);
  s.valid = AsBool(f[7]);
  return s;
}

SceneData ReadScene(const Value& root, SceneMarks* marks) {
  const MapReader top(root, {"scene"});
  const MapReader m(top.Require("scene"),
                    {"scenario_id", "timestamps_s", "current_index", "sdc_index", "tracks",
                     "map_features", "goal", "tracks_to_predict", "objects_of_interest"});
  marks->scene = m.self().mark;
  SceneData d;
  d.scenario_id = AsString(m.Require("scenario_id"));
  const Value& timestamps = m.Require("timestamps_s");
  marks->timestamps = timestamps.mark;
  for (const Value& t : Items(timestamps)) d.timestamps_s.push_back(AsDouble(t));
  const Value& current = m.Require("current_index");
  marks->current_index = current.mark;
  d.current_index = AsInt(current, 0, std::numeric_limits<int>::max());
  const Value& sdc = m.Require("sdc_index");
  marks->sdc_index = sdc.mark;
  d.sdc_index = AsInt(sdc, 0, std::numeric_limits<int>::max());
  for (const Value& item : Items(m.Require("tracks"))) {
    const MapReader t(item, {"id", "type", "states"});
    Track track;
    track.id = AsInt64(t.Require("id"));
    const Value& type = t.Require("type");
    try {
      track.type = ParseAgentType(AsString(type));
    } catch (const std::invalid_argument& e) {
      type.Fail(e.what());
    }
    marks->tracks.push_back(item.mark);
    marks->states.emplace_back();
    for (const Value& state : Items(t.Require("states"))) {
      marks->states.back().push_back(state.mark);
      track.states.push_back(ReadState(state));
    }
    d.tracks.push_back(std::move(track));
  }
  if (auto* x = m.Find("map_features")) {
    for (const Value& item : Items(*x)) {
      const MapReader f(item, {"id", "type", "points", "speed_limit_mps"});
      MapFeature feature;
      feature.id = AsInt64(f.Require("id"));
      const Value& type = f.Require("type");
      try {
        feature.type = ParseMapFeatureType(AsString(type));
      } catch (const std::invalid_argument& e) {
        type.Fail(e.what());
      }
      feature.points = AsPoints(f.Require("points"));
      if (auto* s = f.Find("speed_limit_mps")) feature.speed_limit_mps = NonNegative(*s);
      marks->features.push_back(item.mark);
      d.map_features.push_back(std::move(feature));
    }
  }
  if (auto* x = m.Find("goal")) {
    marks->goal = x->mark;
    const MapReader g(
        *x, {"position", "tolerance_m", "desired_speed_mps", "route", "regions",
             "has_position_goal", "time_window_s", "orientation_range_rad", "speed_range_mps"});
    PlanningGoal goal;
    goal.position = AsVec2(g.Require("position"));
    if (auto* s = g.Find("tolerance_m")) goal.tolerance_m = Positive(*s);
    if (auto* s = g.Find("desired_speed_mps")) goal.desired_speed_mps = NonNegative(*s);
    if (auto* s = g.Find("route")) goal.route = AsPoints(*s);
    if (auto* s = g.Find("regions"))
      for (const Value& region : Items(*s)) goal.regions.push_back(AsPoints(region));
    if (auto* s = g.Find("has_position_goal")) goal.has_position_goal = AsBool(*s);
    // Ranges are [start, end] pairs; Scene::Validate checks start <= end.
    const auto range = [&](const char* key) -> std::optional<std::pair<double, double>> {
      const Value* s = g.Find(key);
      if (!s) return std::nullopt;
      const Vec2 v = AsVec2(*s);
      return std::make_pair(v.x, v.y);
    };
    goal.time_window_s = range("time_window_s");
    goal.orientation_range_rad = range("orientation_range_rad");
    goal.speed_range_mps = range("speed_range_mps");
    d.goal = goal;
  }
  if (auto* x = m.Find("tracks_to_predict")) {
    marks->tracks_to_predict = x->mark;
    for (const Value& item : Items(*x))
      d.tracks_to_predict.push_back(AsInt(item, 0, std::numeric_limits<int>::max()));
  }
  if (auto* x = m.Find("objects_of_interest"))
    for (const Value& item : Items(*x)) d.objects_of_interest.push_back(AsInt64(item));
  return d;
}

// ---------------------------------------------------------------------------------------------
// Writing.

std::string Num(double v, const std::string& field) {
  if (!std::isfinite(v))
    throw std::invalid_argument("cannot write " + field + " = " + std::to_string(v) +
                                ": the scenario format needs a finite number");
  return ExactDouble(v);
}

std::string NumOrInf(double v, const std::string& field) {
  if (v == std::numeric_limits<double>::infinity()) return ".inf";
  return Num(v, field);
}

bool IsValidUtf8(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      ++i;
      continue;
    }
    const std::size_t length = (c & 0xE0) == 0xC0   ? 2
                               : (c & 0xF0) == 0xE0 ? 3
                               : (c & 0xF8) == 0xF0 ? 4
                                                    : 0;
    if (length == 0 || c < 0xC2 || c > 0xF4 || i + length > s.size()) return false;
    for (std::size_t k = 1; k < length; ++k)
      if ((static_cast<unsigned char>(s[i + k]) & 0xC0) != 0x80) return false;
    i += length;
  }
  return true;
}

/// A YAML scalar for `s`: plain when that is unambiguous (a name such as east_1 or
/// pedestrian-between-parked-cars), double-quoted with escapes otherwise.
std::string Str(const std::string& s, const std::string& field) {
  if (!IsValidUtf8(s))
    throw std::invalid_argument("cannot write " + field + ": it is not UTF-8 text");
  const bool starts_well =
      !s.empty() && (std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_');
  const bool plain_chars = std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
           c == '/';
  });
  std::string lower;
  for (char c : s) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  static const char* const kReserved[] = {"true", "false", "null", "yes", "no",
                                          "on",   "off",   "y",    "n"};
  const bool reserved = std::any_of(std::begin(kReserved), std::end(kReserved),
                                    [&](const char* r) { return lower == r; });
  if (starts_well && plain_chars && !reserved) return s;
  std::string out = "\"";
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"') {
      out += "\\\"";
    } else if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string Point(const Vec2& p, const std::string& field) {
  return "[" + Num(p.x, field + ".x") + ", " + Num(p.y, field + ".y") + "]";
}

/// Writes `points` as a block list of [x, y] pairs under `key` at `indent`.
void WritePoints(std::ostringstream& out, const std::string& indent, const std::string& key,
                 const std::vector<Vec2>& points, const std::string& field) {
  if (points.empty()) {
    out << indent << key << ": []\n";
    return;
  }
  out << indent << key << ":\n";
  for (std::size_t i = 0; i < points.size(); ++i)
    out << indent << "  - " << Point(points[i], field + "[" + std::to_string(i) + "]") << "\n";
}

void WriteRoute(std::ostringstream& out, const std::string& indent, const RouteSpec& route,
                const std::string& field) {
  if (!route.lanes.empty() && !route.points.empty())
    throw std::invalid_argument("cannot write " + field +
                                ": it has both lanes and points (the format holds one)");
  out << indent << "route:\n";
  if (!route.lanes.empty()) {
    out << indent << "  lanes: [";
    for (std::size_t i = 0; i < route.lanes.size(); ++i)
      out << (i ? ", " : "") << Str(route.lanes[i], field + ".lanes[" + std::to_string(i) + "]");
    out << "]\n";
  } else {
    WritePoints(out, indent + "  ", "points", route.points, field + ".points");
  }
}

void WriteStops(std::ostringstream& out, const std::string& indent,
                const std::vector<StopSpec>& stops, const std::string& field) {
  if (stops.empty()) return;
  out << indent << "stops:\n";
  for (std::size_t i = 0; i < stops.size(); ++i) {
    const std::string f = field + "[" + std::to_string(i) + "]";
    out << indent << "  - {at_s: " << Num(stops[i].at_s, f + ".at_s")
        << ", duration_s: " << NumOrInf(stops[i].duration_s, f + ".duration_s") << "}\n";
  }
}

std::string Bool(bool b) {
  return b ? "true" : "false";
}

/// Throws when an agent field its behaviour does not use holds a non-default value (the file
/// would silently lose it).
void CheckUnused(const AgentSpec& a, const std::string& field) {
  const AgentSpec defaults;
  const auto fail = [&](const char* name) {
    throw std::invalid_argument("cannot write " + field + "." + name + ": behavior '" +
                                BehaviorKindName(a.behavior) + "' does not use it");
  };
  if (a.behavior == BehaviorKind::kParked) {
    if (!(a.route == defaults.route)) fail("route");
    if (a.start_s != 0.0) fail("start_s");
    if (a.speed_mps != 0.0) fail("speed_mps");
    if (a.start_time_s != 0.0) fail("start_time_s");
    if (!a.stops.empty()) fail("stops");
    if (!(a.idm == defaults.idm)) fail("idm");
  } else {
    const bool pose_default = a.pose.center == Vec2{} && a.pose.heading == 0.0 &&
                              a.pose.length == 0.0 && a.pose.width == 0.0;
    if (!pose_default) fail("pose");
    if (a.behavior == BehaviorKind::kWalkPath && !(a.idm == defaults.idm)) fail("idm");
  }
}

// ---------------------------------------------------------------------------------------------
// Files.

std::string ReadFileOrThrow(const std::string& path) {
  try {
    return ReadWholeFile(path);
  } catch (const std::exception& e) {
    throw ScenarioFileError(e.what());
  }
}

}  // namespace

ScenarioFileKind DetectScenarioFileKind(const std::string& text, const std::string& source_name) {
  return RootIsScene(LoadRoot(text, &source_name)) ? ScenarioFileKind::kScene
                                                   : ScenarioFileKind::kSpec;
}

ScenarioSpec ParseScenarioSpecYaml(const std::string& text, const std::string& source_name) {
  const Value root = LoadRoot(text, &source_name);
  SpecMarks marks;
  return ReadSpec(root, &marks);
}

ScenarioSpec LoadScenarioSpecYaml(const std::string& path) {
  return ParseScenarioSpecYaml(ReadFileOrThrow(path), path);
}

std::string ScenarioSpecToYaml(const ScenarioSpec& spec) {
  std::ostringstream out;
  out << "name: " << Str(spec.name, "name") << "\n";
  out << "description: " << Str(spec.description, "description") << "\n";

  const LayoutSpec& l = spec.layout;
  const LayoutSpec defaults;
  out << "layout:\n";
  out << "  kind: " << LayoutKindName(l.kind) << "\n";
  out << "  lanes_per_direction: " << l.lanes_per_direction << "\n";
  out << "  lane_width_m: " << Num(l.lane_width_m, "layout.lane_width_m") << "\n";
  out << "  parking_lanes: " << Bool(l.parking_lanes) << "\n";
  out << "  parking_lane_width_m: " << Num(l.parking_lane_width_m, "layout.parking_lane_width_m")
      << "\n";
  out << "  sidewalk_width_m: " << Num(l.sidewalk_width_m, "layout.sidewalk_width_m") << "\n";
  out << "  arm_length_m: " << Num(l.arm_length_m, "layout.arm_length_m") << "\n";
  out << "  speed_limit_mps: " << Num(l.speed_limit_mps, "layout.speed_limit_mps") << "\n";
  out << "  buildings: " << Bool(l.buildings) << "\n";
  out << "  building_setback_m: " << Num(l.building_setback_m, "layout.building_setback_m") << "\n";
  out << "  building_depth_m: " << Num(l.building_depth_m, "layout.building_depth_m") << "\n";
  out << "  crosswalks: " << Bool(l.crosswalks) << "\n";
  // The parking-lot geometry only where it matters (or differs from the defaults).
  if (l.kind == LayoutKind::kParkingLot || l.parking_rows != defaults.parking_rows ||
      l.spaces_per_row != defaults.spaces_per_row || !(l.space_width_m == defaults.space_width_m) ||
      !(l.space_length_m == defaults.space_length_m) ||
      !(l.aisle_width_m == defaults.aisle_width_m)) {
    out << "  parking_rows: " << l.parking_rows << "\n";
    out << "  spaces_per_row: " << l.spaces_per_row << "\n";
    out << "  space_width_m: " << Num(l.space_width_m, "layout.space_width_m") << "\n";
    out << "  space_length_m: " << Num(l.space_length_m, "layout.space_length_m") << "\n";
    out << "  aisle_width_m: " << Num(l.aisle_width_m, "layout.aisle_width_m") << "\n";
  }

  if (!spec.obstacles.empty()) {
    out << "obstacles:\n";
    for (std::size_t i = 0; i < spec.obstacles.size(); ++i) {
      const ObstacleSpec& o = spec.obstacles[i];
      const std::string f = "obstacles[" + std::to_string(i) + "]";
      out << "  - name: " << Str(o.name, f + ".name") << "\n";
      out << "    center: " << Point(o.box.center, f + ".center") << "\n";
      out << "    heading_rad: " << Num(o.box.heading, f + ".heading_rad") << "\n";
      out << "    length_m: " << Num(o.box.length, f + ".length_m") << "\n";
      out << "    width_m: " << Num(o.box.width, f + ".width_m") << "\n";
    }
  }

  const EgoSpec& e = spec.ego;
  out << "ego:\n";
  out << "  id: " << e.id << "\n";
  out << "  length_m: " << Num(e.length_m, "ego.length_m") << "\n";
  out << "  width_m: " << Num(e.width_m, "ego.width_m") << "\n";
  WriteRoute(out, "  ", e.route, "ego.route");
  out << "  start_s: " << Num(e.start_s, "ego.start_s") << "\n";
  out << "  speed_mps: " << Num(e.speed_mps, "ego.speed_mps") << "\n";
  out << "  goal_s: " << Num(e.goal_s, "ego.goal_s") << "\n";
  out << "  goal_tolerance_m: " << Num(e.goal_tolerance_m, "ego.goal_tolerance_m") << "\n";
  WriteStops(out, "  ", e.stops, "ego.stops");

  if (!spec.agents.empty()) {
    out << "agents:\n";
    for (std::size_t i = 0; i < spec.agents.size(); ++i) {
      const AgentSpec& a = spec.agents[i];
      const std::string f = "agents[" + std::to_string(i) + "]";
      CheckUnused(a, f);
      out << "  - id: " << a.id << "\n";
      out << "    type: " << AgentTypeName(a.type) << "\n";
      out << "    behavior: " << BehaviorKindName(a.behavior) << "\n";
      out << "    length_m: " << Num(a.length_m, f + ".length_m") << "\n";
      out << "    width_m: " << Num(a.width_m, f + ".width_m") << "\n";
      if (a.behavior == BehaviorKind::kParked) {
        out << "    pose: {center: " << Point(a.pose.center, f + ".pose.center")
            << ", heading_rad: " << Num(a.pose.heading, f + ".pose.heading_rad") << "}\n";
        continue;
      }
      WriteRoute(out, "    ", a.route, f + ".route");
      out << "    start_s: " << Num(a.start_s, f + ".start_s") << "\n";
      out << "    speed_mps: " << Num(a.speed_mps, f + ".speed_mps") << "\n";
      out << "    start_time_s: " << Num(a.start_time_s, f + ".start_time_s") << "\n";
      WriteStops(out, "    ", a.stops, f + ".stops");
      if (a.behavior == BehaviorKind::kDriveRoute && !(a.idm == IdmParams{})) {
        const IdmParams& p = a.idm;
        out << "    idm: {time_headway_s: " << Num(p.time_headway_s, f + ".idm.time_headway_s")
            << ", min_gap_m: " << Num(p.min_gap_m, f + ".idm.min_gap_m")
            << ", max_accel_mps2: " << Num(p.max_accel_mps2, f + ".idm.max_accel_mps2")
            << ", comfort_decel_mps2: " << Num(p.comfort_decel_mps2, f + ".idm.comfort_decel_mps2")
            << ", exponent: " << Num(p.exponent, f + ".idm.exponent") << "}\n";
      }
    }
  }

  if (spec.expectations) {
    const ExpectationsSpec& x = *spec.expectations;
    out << "expectations:\n";
    out << "  no_collision: " << Bool(x.no_collision) << "\n";
    out << "  min_progress_m: " << Num(x.min_progress_m, "expectations.min_progress_m") << "\n";
    if (x.max_time_to_goal_s)
      out << "  max_time_to_goal_s: "
          << Num(*x.max_time_to_goal_s, "expectations.max_time_to_goal_s") << "\n";
    if (x.min_clearance_m)
      out << "  min_clearance_m: " << Num(*x.min_clearance_m, "expectations.min_clearance_m")
          << "\n";
    if (!x.predictors.empty()) {
      out << "  predictors: [";
      for (std::size_t i = 0; i < x.predictors.size(); ++i)
        out << (i ? ", " : "")
            << Str(x.predictors[i], "expectations.predictors[" + std::to_string(i) + "]");
      out << "]\n";
    }
  }
  return out.str();
}

void SaveScenarioSpecYaml(const ScenarioSpec& spec, const std::string& path) {
  WriteFileAtomically(path, ScenarioSpecToYaml(spec));
}

namespace {

Scene SceneFromRoot(const Value& root, const std::string& source_name) {
  if (!RootIsScene(root))
    root.Fail("not an explicit-scene file (expected the top-level key 'scene')");
  SceneMarks marks;
  SceneData data = ReadScene(root, &marks);
  try {
    return Scene(std::move(data));
  } catch (const InvalidSceneError& e) {
    RethrowSceneError(e.what(), marks, source_name);
  }
}

}  // namespace

Scene ParseSceneYaml(const std::string& text, const std::string& source_name) {
  return SceneFromRoot(LoadRoot(text, &source_name), source_name);
}

std::string SceneToYaml(const Scene& scene) {
  const SceneData& d = scene.data();
  std::ostringstream out;
  out << "scene:\n";
  out << "  scenario_id: " << Str(d.scenario_id, "scenario_id") << "\n";
  out << "  timestamps_s: [";
  for (std::size_t i = 0; i < d.timestamps_s.size(); ++i)
    out << (i ? ", " : "") << Num(d.timestamps_s[i], "timestamps_s[" + std::to_string(i) + "]");
  out << "]\n";
  out << "  current_index: " << d.current_index << "\n";
  out << "  sdc_index: " << d.sdc_index << "\n";
  out << "  tracks:\n";
  for (std::size_t t = 0; t < d.tracks.size(); ++t) {
    const Track& track = d.tracks[t];
    const std::string f = "tracks[" + std::to_string(t) + "]";
    out << "    - id: " << track.id << "\n";
    out << "      type: " << AgentTypeName(track.type) << "\n";
    out << "      # [x, y, heading, vx, vy, length, width, valid]\n";
    out << "      states:\n";
    for (std::size_t s = 0; s < track.states.size(); ++s) {
      const AgentState& st = track.states[s];
      const std::string g = f + ".states[" + std::to_string(s) + "]";
      out << "        - [" << Num(st.x, g) << ", " << Num(st.y, g) << ", " << Num(st.heading, g)
          << ", " << Num(st.vx, g) << ", " << Num(st.vy, g) << ", " << Num(st.length, g) << ", "
          << Num(st.width, g) << ", " << Bool(st.valid) << "]\n";
    }
  }
  if (!d.map_features.empty()) {
    out << "  map_features:\n";
    for (std::size_t i = 0; i < d.map_features.size(); ++i) {
      const MapFeature& m = d.map_features[i];
      const std::string f = "map_features[" + std::to_string(i) + "]";
      out << "    - id: " << m.id << "\n";
      out << "      type: " << MapFeatureTypeName(m.type) << "\n";
      out << "      speed_limit_mps: " << Num(m.speed_limit_mps, f + ".speed_limit_mps") << "\n";
      WritePoints(out, "      ", "points", m.points, f + ".points");
    }
  }
  if (d.goal) {
    const PlanningGoal& g = *d.goal;
    out << "  goal:\n";
    out << "    position: " << Point(g.position, "goal.position") << "\n";
    out << "    tolerance_m: " << Num(g.tolerance_m, "goal.tolerance_m") << "\n";
    out << "    desired_speed_mps: " << Num(g.desired_speed_mps, "goal.desired_speed_mps") << "\n";
    WritePoints(out, "    ", "route", g.route, "goal.route");
    // The refinements are written only when set, so point goals read as before.
    if (!g.regions.empty()) {
      out << "    regions:\n";
      for (std::size_t r = 0; r < g.regions.size(); ++r) {
        const std::string field = "goal.regions[" + std::to_string(r) + "]";
        out << "      - [";
        for (std::size_t p = 0; p < g.regions[r].size(); ++p)
          out << (p ? ", " : "") << Point(g.regions[r][p], field + "[" + std::to_string(p) + "]");
        out << "]\n";
      }
    }
    if (!g.has_position_goal) out << "    has_position_goal: false\n";
    const auto range = [&](const char* key, const std::optional<std::pair<double, double>>& r) {
      if (!r) return;
      const std::string field = std::string("goal.") + key;
      out << "    " << key << ": [" << Num(r->first, field + "[0]") << ", "
          << Num(r->second, field + "[1]") << "]\n";
    };
    range("time_window_s", g.time_window_s);
    range("orientation_range_rad", g.orientation_range_rad);
    range("speed_range_mps", g.speed_range_mps);
  }
  if (!d.tracks_to_predict.empty()) {
    out << "  tracks_to_predict: [";
    for (std::size_t i = 0; i < d.tracks_to_predict.size(); ++i)
      out << (i ? ", " : "") << d.tracks_to_predict[i];
    out << "]\n";
  }
  if (!d.objects_of_interest.empty()) {
    out << "  objects_of_interest: [";
    for (std::size_t i = 0; i < d.objects_of_interest.size(); ++i)
      out << (i ? ", " : "") << d.objects_of_interest[i];
    out << "]\n";
  }
  return out.str();
}

void SaveSceneYaml(const Scene& scene, const std::string& path) {
  WriteFileAtomically(path, SceneToYaml(scene));
}

Scene ParseSceneFile(const std::string& text, const std::string& source_name) {
  const Value root = LoadRoot(text, &source_name);
  if (RootIsScene(root)) return SceneFromRoot(root, source_name);
  SpecMarks marks;
  const ScenarioSpec spec = ReadSpec(root, &marks);
  try {
    return CompileScenario(spec);
  } catch (const InvalidScenarioError& e) {
    RethrowCompileError(e.what(), spec, marks, source_name);
  } catch (const InvalidSceneError& e) {
    FailAt(source_name, marks.root, "", std::string("the compiled scene is invalid: ") + e.what());
  }
}

Scene LoadSceneFile(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".yaml" && ext != ".yml")
    throw ScenarioFileError(path + ": unsupported scene file extension '" + ext +
                            "' (expected .yaml or .yml)");
  return ParseSceneFile(ReadFileOrThrow(path), path);
}

}  // namespace occplan
