#include "document.h"

#include <pugixml.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <set>

#include "occplan/commonroad/commonroad.h"

namespace occplan::commonroad {
namespace {

/// Ids are multiplied by 1000 to derive map feature ids (docs/commonroad.md), so they must stay
/// well inside int64.
constexpr std::int64_t kMaxAbsId = 9'000'000'000'000'000LL / 1000;
/// Time steps beyond this are rejected (a scene that long could not be held in memory anyway).
constexpr double kMaxTimeStep = 1e8;

/// Every number read must lie within +-kMaxAbsValue, so that no arithmetic on them overflows.
constexpr double kMaxAbsValue = 1e9;

/// Traffic sign ids that mean "maximum speed" (German/French/Spanish/... 274, US R2-1); their
/// additionalValue is the limit in m/s in CommonRoad 2020a.
const std::set<std::string>& MaxSpeedSignIds() {
  static const std::set<std::string> ids = {"274", "R2-1", "MAX_SPEED"};
  return ids;
}

std::string Trim(const char* text) {
  std::string s = text ? text : "";
  const auto not_space = [](unsigned char c) { return !std::isspace(c); };
  s.erase(s.begin(), std::find_if(s.begin(), s.end(), not_space));
  s.erase(std::find_if(s.rbegin(), s.rend(), not_space).base(), s.end());
  return s;
}

/// Text for a message: quoted, control bytes escaped, long text cut.
std::string Quote(const std::string& s) {
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) {
      static const char* kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (s.size() > 40) out += "...";
  return out + "'";
}

/// Strict decimal number: optional sign, digits, fraction, exponent; nothing else.
bool ParseNumber(const std::string& s, double* value) {
  if (s.empty()) return false;
  const char* begin = s.data();
  const char* end = s.data() + s.size();
  if (*begin == '+') ++begin;
  if (begin == end ||
      !(std::isdigit(static_cast<unsigned char>(*begin)) || *begin == '.' || *begin == '-'))
    return false;
  const auto result = std::from_chars(begin, end, *value, std::chars_format::general);
  return result.ec == std::errc() && result.ptr == end && std::isfinite(*value);
}

std::string FormatNumber(double v) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v);
  return std::string(buffer, result.ptr);
}

std::string ElementName(const pugi::xml_node& n) {
  return std::string("<") + n.name() + ">";
}

class Reader {
 public:
  explicit Reader(const Reporter& reporter) : reporter_(reporter) {}

  int Line(const pugi::xml_node& n) const { return reporter_.LineOf(n.offset_debug()); }

  [[noreturn]] void Fail(const pugi::xml_node& n, const std::string& where,
                         const std::string& message) const {
    reporter_.Fail(Line(n), where, message);
  }

  /// The only child element called `name`, or a null node; fails when there are several.
  pugi::xml_node Optional(const pugi::xml_node& parent, const char* name,
                          const std::string& where) const {
    pugi::xml_node found = parent.child(name);
    if (found && found.next_sibling(name))
      Fail(found.next_sibling(name), where, "more than one <" + std::string(name) + ">");
    return found;
  }

  pugi::xml_node Required(const pugi::xml_node& parent, const char* name,
                          const std::string& where) const {
    pugi::xml_node found = Optional(parent, name, where);
    if (!found) Fail(parent, where, "missing <" + std::string(name) + ">");
    return found;
  }

  double Number(const pugi::xml_node& n, const std::string& where) const {
    const std::string text = Trim(n.text().get());
    double v = 0.0;
    if (!ParseNumber(text, &v))
      Fail(n, where, ElementName(n) + " " + Quote(text) + " is not a finite number");
    if (std::abs(v) > kMaxAbsValue)
      Fail(n, where, ElementName(n) + " " + text + " is outside [-1e9, 1e9]");
    return v;
  }

  double RequiredNumber(const pugi::xml_node& parent, const char* name,
                        const std::string& where) const {
    return Number(Required(parent, name, where), where);
  }

  double PositiveNumber(const pugi::xml_node& parent, const char* name,
                        const std::string& where) const {
    const pugi::xml_node n = Required(parent, name, where);
    const double v = Number(n, where);
    if (!(v > 0.0))
      Fail(n, where, ElementName(n) + " is " + Trim(n.text().get()) + " (must be > 0)");
    return v;
  }

  /// An integer id attribute (`id` or `ref`).
  std::int64_t IdAttribute(const pugi::xml_node& n, const char* attribute,
                           const std::string& where) const {
    const pugi::xml_attribute a = n.attribute(attribute);
    if (!a) Fail(n, where, ElementName(n) + " has no " + attribute + " attribute");
    const std::string text = Trim(a.value());
    std::int64_t v = 0;
    const char* begin = text.data();
    const char* end = text.data() + text.size();
    if (begin != end && *begin == '+') ++begin;
    const auto result = std::from_chars(begin, end, v);
    if (text.empty() || result.ec != std::errc() || result.ptr != end)
      Fail(n, where, ElementName(n) + " " + attribute + " " + Quote(text) + " is not an integer");
    if (v > kMaxAbsId || v < -kMaxAbsId)
      Fail(n, where,
           ElementName(n) + " " + attribute + " " + text + " is out of range (|id| <= 9e15)");
    return v;
  }

  /// <exact> or <intervalStart> + <intervalEnd>.
  Value ReadValue(const pugi::xml_node& n, const std::string& where) const {
    const std::string at = where + ": " + n.name();
    const pugi::xml_node exact = Optional(n, "exact", at);
    const pugi::xml_node start = Optional(n, "intervalStart", at);
    const pugi::xml_node end = Optional(n, "intervalEnd", at);
    Value v;
    if (exact) {
      if (start || end) Fail(n, at, "both <exact> and an interval");
      v.value = v.start = v.end = Number(exact, at);
      return v;
    }
    if (!start || !end) Fail(n, at, "needs <exact> or both <intervalStart> and <intervalEnd>");
    v.start = Number(start, at);
    v.end = Number(end, at);
    if (v.start > v.end)
      Fail(n, at,
           "interval start " + Trim(start.text().get()) + " > end " + Trim(end.text().get()));
    v.value = 0.5 * (v.start + v.end);
    if (!std::isfinite(v.value)) Fail(n, at, "interval centre overflows");
    return v;
  }

  /// An integral time step, exact or as an interval of one step.
  std::int64_t ReadTimeStep(const pugi::xml_node& n, const std::string& where) const {
    const Value v = ReadValue(n, where);
    if (v.start != v.end)
      Fail(n, where, "<time> is an interval; an obstacle or initial state needs one time step");
    if (v.value != std::floor(v.value) || v.value < 0.0 || v.value > kMaxTimeStep)
      Fail(n, where,
           "<time> " + FormatNumber(v.value) + " is not a time step (an integer in [0, 1e8])");
    return static_cast<std::int64_t>(v.value);
  }

  /// <x> and <y> of `n`; `at` names `n` itself in messages.
  Vec2 ReadXY(const pugi::xml_node& n, const std::string& at) const {
    return {RequiredNumber(n, "x", at), RequiredNumber(n, "y", at)};
  }

  Vec2 ReadPoint(const pugi::xml_node& n, const std::string& where) const {
    return ReadXY(n, where + ": " + n.name());
  }

  std::vector<Vec2> ReadPoints(const pugi::xml_node& n, const std::string& where,
                               std::size_t min_points) const {
    std::vector<Vec2> points;
    for (const pugi::xml_node& p : n.children("point"))
      points.push_back(
          ReadXY(p, where + ": " + n.name() + " point " + std::to_string(points.size())));
    if (points.size() < min_points)
      Fail(n, where,
           ElementName(n) + " has " + std::to_string(points.size()) + " points, needs at least " +
               std::to_string(min_points));
    return points;
  }

  /// A <rectangle>, <circle> or <polygon> element; nullopt for any other element name.
  std::optional<Shape> ReadShape(const pugi::xml_node& n, const std::string& where) const {
    const std::string name = n.name();
    const std::string at = where + ": " + name;
    Shape s;
    if (name == "rectangle") {
      s.kind = Shape::Kind::kRectangle;
      s.length = PositiveNumber(n, "length", at);
      s.width = PositiveNumber(n, "width", at);
      if (auto o = Optional(n, "orientation", at)) s.orientation = Number(o, at);
      if (auto c = Optional(n, "center", at)) s.center = ReadPoint(c, at);
    } else if (name == "circle") {
      s.kind = Shape::Kind::kCircle;
      s.radius = PositiveNumber(n, "radius", at);
      if (auto c = Optional(n, "center", at)) s.center = ReadPoint(c, at);
    } else if (name == "polygon") {
      s.kind = Shape::Kind::kPolygon;
      s.points = ReadPoints(n, where, 3);
    } else {
      return std::nullopt;
    }
    return s;
  }

  /// An obstacle's <shape>: one or more shapes (a shape group).
  std::vector<Shape> ReadObstacleShape(const pugi::xml_node& n, const std::string& where) const {
    std::vector<Shape> shapes;
    for (const pugi::xml_node& c : n.children()) {
      if (c.type() != pugi::node_element) continue;
      auto s = ReadShape(c, where + ": shape");
      if (!s)
        Fail(c, where + ": shape",
             "unsupported shape " + ElementName(c) + " (rectangle, circle or polygon)");
      shapes.push_back(*s);
    }
    if (shapes.empty()) Fail(n, where, "<shape> holds no rectangle, circle or polygon");
    return shapes;
  }

  /// An obstacle or initial state's <position>: a point, or shapes standing for an interval
  /// (their centroid).
  Vec2 ReadStatePosition(const pugi::xml_node& n, const std::string& where) const {
    std::optional<Vec2> point;
    std::vector<std::vector<Vec2>> polygons;
    for (const pugi::xml_node& c : n.children()) {
      if (c.type() != pugi::node_element) continue;
      if (std::string(c.name()) == "point") {
        if (point || !polygons.empty()) Fail(c, where, "<position> holds more than one value");
        point = ReadPoint(c, where + ": position");
        continue;
      }
      auto s = ReadShape(c, where + ": position");
      if (!s)
        Fail(c, where + ": position",
             "unsupported " + ElementName(c) +
                 " in a state position (point, rectangle, circle or polygon)");
      if (point) Fail(c, where, "<position> holds more than one value");
      polygons.push_back(ShapePolygon(*s));
    }
    if (point) return *point;
    if (polygons.empty()) Fail(n, where, "empty <position>");
    return PolygonsCentroid(polygons);
  }

  State ReadState(const pugi::xml_node& n, const std::string& where) const {
    State s;
    s.where = where;
    s.line = Line(n);
    s.time_step = ReadTimeStep(Required(n, "time", where), where);
    s.position = ReadStatePosition(Required(n, "position", where), where);
    if (auto o = Optional(n, "orientation", where)) s.orientation = ReadValue(o, where).value;
    if (auto v = Optional(n, "velocity", where)) s.velocity = ReadValue(v, where).value;
    return s;
  }

  Obstacle ReadObstacle(const pugi::xml_node& n, bool is_static) const {
    Obstacle o;
    o.is_static = is_static;
    o.line = Line(n);
    const std::string kind = is_static ? "staticObstacle" : "dynamicObstacle";
    o.id = IdAttribute(n, "id", kind);
    o.where = kind + " " + std::to_string(o.id);
    o.type = Trim(Required(n, "type", o.where).text().get());
    o.shapes = ReadObstacleShape(Required(n, "shape", o.where), o.where);
    o.states.push_back(ReadState(Required(n, "initialState", o.where), o.where + ": initialState"));
    if (!is_static) {
      if (auto trajectory = Optional(n, "trajectory", o.where)) {
        int index = 0;
        for (const pugi::xml_node& st : trajectory.children("state"))
          o.states.push_back(ReadState(st, o.where + ": state " + std::to_string(index++)));
      }
    }
    std::stable_sort(o.states.begin(), o.states.end(),
                     [](const State& a, const State& b) { return a.time_step < b.time_step; });
    for (std::size_t i = 1; i < o.states.size(); ++i)
      if (o.states[i].time_step == o.states[i - 1].time_step)
        reporter_.Fail(o.states[i].line, o.states[i].where,
                       "time step " + std::to_string(o.states[i].time_step) + " repeats (also in " +
                           o.states[i - 1].where + ")");
    return o;
  }

  Lanelet ReadLanelet(const pugi::xml_node& n) const {
    Lanelet l;
    l.line = Line(n);
    l.id = IdAttribute(n, "id", "lanelet");
    l.where = "lanelet " + std::to_string(l.id);
    l.left = ReadPoints(Required(n, "leftBound", l.where), l.where, 2);
    l.right = ReadPoints(Required(n, "rightBound", l.where), l.where, 2);
    if (auto a = Optional(n, "adjacentLeft", l.where))
      l.adjacent_left = IdAttribute(a, "ref", l.where);
    if (auto a = Optional(n, "adjacentRight", l.where))
      l.adjacent_right = IdAttribute(a, "ref", l.where);
    for (const pugi::xml_node& t : n.children("laneletType"))
      l.types.push_back(Trim(t.text().get()));
    for (const pugi::xml_node& t : n.children("trafficSignRef"))
      l.traffic_signs.push_back(IdAttribute(t, "ref", l.where));
    return l;
  }

  /// Smallest maximum-speed value of a traffic sign, if it carries one.
  std::optional<double> ReadSpeedLimit(const pugi::xml_node& n, const std::string& where) const {
    std::optional<double> limit;
    for (const pugi::xml_node& e : n.children("trafficSignElement")) {
      const std::string id = Trim(e.child("trafficSignID").text().get());
      if (!MaxSpeedSignIds().count(id)) continue;
      const pugi::xml_node value = e.child("additionalValue");
      if (!value) continue;  // A maximum-speed sign without its value tells nothing.
      const double v = Number(value, where + ": trafficSignElement " + id);
      if (v < 0.0) Fail(value, where, "maximum speed " + Trim(value.text().get()) + " is negative");
      limit = limit ? std::min(*limit, v) : v;
    }
    return limit;
  }

  GoalState ReadGoal(const pugi::xml_node& n, const std::string& where) const {
    GoalState g;
    g.where = where;
    g.line = Line(n);
    if (auto t = Optional(n, "time", where)) {
      g.time = ReadValue(t, where);
      if (g.time->start < 0.0 || g.time->end > kMaxTimeStep)
        Fail(t, where, "<time> outside the time steps [0, 1e8]");
    }
    if (auto o = Optional(n, "orientation", where)) g.orientation = ReadValue(o, where);
    if (auto v = Optional(n, "velocity", where)) g.velocity = ReadValue(v, where);
    if (auto p = Optional(n, "position", where)) {
      g.has_position = true;
      const std::string at = where + ": position";
      for (const pugi::xml_node& c : p.children()) {
        if (c.type() != pugi::node_element) continue;
        const std::string name = c.name();
        if (name == "point") {
          if (g.point) Fail(c, at, "more than one <point>");
          g.point = ReadPoint(c, at);
        } else if (name == "lanelet") {
          g.lanelets.push_back(IdAttribute(c, "ref", at));
        } else if (auto s = ReadShape(c, at)) {
          g.shapes.push_back(*s);
        } else {
          Fail(c, at,
               "unsupported " + ElementName(c) +
                   " in a goal position (point, rectangle, circle, polygon or lanelet)");
        }
      }
      if (!g.point && g.shapes.empty() && g.lanelets.empty()) Fail(p, where, "empty <position>");
      if (g.point && (!g.shapes.empty() || !g.lanelets.empty()))
        Fail(p, where, "<position> mixes a <point> with regions");
    }
    return g;
  }

  PlanningProblem ReadProblem(const pugi::xml_node& n) const {
    PlanningProblem p;
    p.line = Line(n);
    p.id = IdAttribute(n, "id", "planningProblem");
    p.where = "planningProblem " + std::to_string(p.id);
    const std::string initial_where = p.where + ": initialState";
    const pugi::xml_node initial = Required(n, "initialState", p.where);
    p.initial = ReadState(initial, initial_where);
    if (!p.initial.orientation) Fail(initial, initial_where, "missing <orientation>");
    if (!p.initial.velocity) Fail(initial, initial_where, "missing <velocity>");
    int index = 0;
    for (const pugi::xml_node& g : n.children("goalState"))
      p.goals.push_back(ReadGoal(g, p.where + ": goalState " + std::to_string(index++)));
    return p;
  }

 private:
  const Reporter& reporter_;
};

}  // namespace

Reporter::Reporter(const std::string& source, const std::string& text) : source_(source) {
  line_starts_.push_back(0);
  for (std::size_t i = 0; i < text.size(); ++i)
    if (text[i] == '\n') line_starts_.push_back(i + 1);
}

int Reporter::LineOf(std::ptrdiff_t offset) const {
  if (offset < 0) return 0;
  const auto it =
      std::upper_bound(line_starts_.begin(), line_starts_.end(), static_cast<std::size_t>(offset));
  return static_cast<int>(it - line_starts_.begin());
}

void Reporter::Fail(int line, const std::string& where, const std::string& message) const {
  std::string text = source_;
  if (line > 0) text += ":" + std::to_string(line);
  text += ": ";
  if (!where.empty()) text += where + ": ";
  throw CommonRoadError(text + message);
}

std::vector<Vec2> ShapePolygon(const Shape& shape) {
  switch (shape.kind) {
    case Shape::Kind::kRectangle: {
      const auto corners =
          OrientedBox{shape.center, shape.orientation, shape.length, shape.width}.Corners();
      return {corners.begin(), corners.end()};
    }
    case Shape::Kind::kCircle: {
      constexpr int kSides = 16;
      std::vector<Vec2> points;
      for (int i = 0; i < kSides; ++i) {
        const double a = 2.0 * M_PI * i / kSides;
        points.push_back(shape.center + Vec2{std::cos(a), std::sin(a)} * shape.radius);
      }
      return points;
    }
    case Shape::Kind::kPolygon:
      break;
  }
  return shape.points;
}

Vec2 PolygonsCentroid(const std::vector<std::vector<Vec2>>& polygons) {
  double area = 0.0, cx = 0.0, cy = 0.0;
  double mean_x = 0.0, mean_y = 0.0;
  std::size_t count = 0;
  for (const auto& polygon : polygons) {
    const std::size_t n = polygon.size();
    // Relative to the first vertex, to keep the products small for far-away coordinates.
    const Vec2 origin = n ? polygon[0] : Vec2{};
    double a = 0.0, x = 0.0, y = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2 p = polygon[i] - origin;
      const Vec2 q = polygon[(i + 1) % n] - origin;
      const double cross = p.Cross(q);
      a += cross;
      x += (p.x + q.x) * cross;
      y += (p.y + q.y) * cross;
      mean_x += polygon[i].x;
      mean_y += polygon[i].y;
      ++count;
    }
    // A clockwise polygon has negative area and its moments flip sign with it.
    if (a != 0.0) {
      const double abs_a = std::abs(a);
      area += abs_a;
      cx += (x / (3.0 * a) + origin.x) * abs_a;
      cy += (y / (3.0 * a) + origin.y) * abs_a;
    }
  }
  if (area > 1e-12) return {cx / area, cy / area};
  if (count == 0) return {};
  return {mean_x / count, mean_y / count};
}

Document ReadDocument(const std::string& text, const Reporter& reporter, bool read_speed_limits) {
  pugi::xml_document xml;
  const pugi::xml_parse_result parsed =
      xml.load_buffer(text.data(), text.size(), pugi::parse_default, pugi::encoding_utf8);
  if (!parsed)
    reporter.Fail(reporter.LineOf(parsed.offset), "",
                  std::string("not well-formed XML: ") + parsed.description());
  const Reader reader(reporter);
  const pugi::xml_node root = xml.document_element();
  if (std::string(root.name()) != "commonRoad")
    reader.Fail(root, "", "the root element is " + ElementName(root) + ", expected <commonRoad>");
  const pugi::xml_attribute version = root.attribute("commonRoadVersion");
  if (!version) reader.Fail(root, "commonRoad", "no commonRoadVersion attribute");
  if (Trim(version.value()) != "2020a")
    reader.Fail(root, "commonRoad",
                "commonRoadVersion " + Quote(version.value()) +
                    " is not supported (only 2020a; convert older files with commonroad-io)");
  Document doc;
  doc.benchmark_id = Trim(root.attribute("benchmarkID").value());
  const pugi::xml_attribute step = root.attribute("timeStepSize");
  if (!step) reader.Fail(root, "commonRoad", "no timeStepSize attribute");
  const std::string step_text = Trim(step.value());
  if (!ParseNumber(step_text, &doc.time_step_s) || !(doc.time_step_s >= 1e-4) ||
      doc.time_step_s > 3600.0)
    reader.Fail(root, "commonRoad",
                "timeStepSize " + Quote(step_text) + " is not a time step in [1e-4, 3600] s");

  std::set<std::int64_t> ids;
  const auto claim = [&](const pugi::xml_node& n, std::int64_t id, const std::string& where) {
    if (!ids.insert(id).second)
      reader.Fail(n, where, "id " + std::to_string(id) + " is already used by another element");
  };
  for (const pugi::xml_node& n : root.children()) {
    if (n.type() != pugi::node_element) continue;
    const std::string name = n.name();
    if (name == "lanelet") {
      doc.lanelets.push_back(reader.ReadLanelet(n));
      claim(n, doc.lanelets.back().id, doc.lanelets.back().where);
    } else if (name == "dynamicObstacle" || name == "staticObstacle") {
      doc.obstacles.push_back(reader.ReadObstacle(n, name == "staticObstacle"));
      claim(n, doc.obstacles.back().id, doc.obstacles.back().where);
    } else if (name == "planningProblem") {
      doc.problems.push_back(reader.ReadProblem(n));
      claim(n, doc.problems.back().id, doc.problems.back().where);
    } else if (name == "trafficSign" && read_speed_limits) {
      const std::int64_t id = reader.IdAttribute(n, "id", "trafficSign");
      if (auto limit = reader.ReadSpeedLimit(n, "trafficSign " + std::to_string(id)))
        doc.speed_limit_signs[id] = *limit;
    }
    // Everything else (location, scenarioTags, trafficLight, intersection, environment
    // obstacles...) does not enter the Scene and is skipped.
  }
  return doc;
}

}  // namespace occplan::commonroad
