#include "core/weather/cf_time.h"

#include <initializer_list>
#include <optional>

#include "absl/strings/ascii.h"
#include "core/weather/weather_units.h"

namespace wxroute {
namespace {

bool IsLeap(int64_t y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

// Seconds in one `unit` of a CF time axis; nullopt when it is not one of the four.
std::optional<double> SecondsPerUnit(const std::string& unit) {
  if (OneOf(unit, {"second", "seconds", "sec", "secs", "s"})) return 1;
  if (OneOf(unit, {"minute", "minutes", "min", "mins"})) return 60;
  if (OneOf(unit, {"hour", "hours", "hr", "hrs", "h"})) return 3600;
  if (OneOf(unit, {"day", "days", "d"})) return 86400;
  return std::nullopt;
}

// A reference time as written after "since".
struct CivilTime {
  int64_t year = 0, month = 0, day = 0, hour = 0, minute = 0;
  double second = 0;
  double offset_seconds = 0;  // the zone's offset east of UTC
};

// Reads "<date>[ <time>][ <zone>]" (normalized: lower case, single blanks) left to right; each
// step returns false where the text does not fit.
class ReferenceTimeParser {
 public:
  explicit ReferenceTimeParser(const std::string& s) : s_(s) {}

  // [-]yyyy-mm-dd, then [t| ]hh[:mm[:ss[.fff]]], then [ ]zone, then the end.
  bool Parse(CivilTime* t) {
    if (!Date(t) || !Clock(t)) return false;
    Eat(' ');
    return Zone(t);
  }

 private:
  bool Date(CivilTime* t) {
    const bool negative_year = Eat('-');
    if (!Number(&t->year, 6) || !Eat('-') || !Number(&t->month, 2) || !Eat('-') ||
        !Number(&t->day, 2)) {
      return false;
    }
    if (negative_year) t->year = -t->year;
    return true;
  }

  bool Clock(CivilTime* t) {
    if (!((Eat('t') || Eat(' ')) && pos_ < s_.size() && absl::ascii_isdigit(s_[pos_]))) {
      return true;  // no time of day
    }
    if (!Number(&t->hour, 2)) return false;
    if (!Eat(':')) return true;
    if (!Number(&t->minute, 2)) return false;
    if (!Eat(':')) return true;
    int64_t whole = 0;
    if (!Number(&whole, 2)) return false;
    t->second = double(whole);
    if (Eat('.')) {
      double scale = 0.1;
      while (pos_ < s_.size() && absl::ascii_isdigit(s_[pos_])) {
        t->second += scale * (s_[pos_] - '0');
        scale *= 0.1;
        ++pos_;
      }
    }
    return true;
  }

  // Z, UTC, GMT, +hh, +hh:mm or +hhmm (or -), or nothing.
  bool Zone(CivilTime* t) {
    if (pos_ >= s_.size()) return true;
    const std::string zone = s_.substr(pos_);
    if (OneOf(zone, {"z", "utc", "gmt"})) {
      pos_ = s_.size();
    } else if (s_[pos_] == '+' || s_[pos_] == '-') {
      const double sign = s_[pos_] == '-' ? -1 : 1;
      ++pos_;
      int64_t oh = 0, om = 0;
      const size_t start = pos_;
      if (!Number(&oh, 2)) return false;
      if (Eat(':')) {
        if (!Number(&om, 2)) return false;
      } else if (pos_ - start == 2 && pos_ < s_.size()) {
        if (!Number(&om, 2)) return false;  // +hhmm
      }
      if (oh > 14 || om > 59) return false;
      t->offset_seconds = sign * double(oh * 3600 + om * 60);
    }
    return pos_ == s_.size();
  }

  bool Number(int64_t* v, int max_digits) {
    const size_t start = pos_;
    int64_t r = 0;
    while (pos_ < s_.size() && pos_ - start < size_t(max_digits) && absl::ascii_isdigit(s_[pos_])) {
      r = r * 10 + (s_[pos_] - '0');
      ++pos_;
    }
    *v = r;
    return pos_ > start;
  }

  bool Eat(char ch) {
    if (pos_ < s_.size() && s_[pos_] == ch) {
      ++pos_;
      return true;
    }
    return false;
  }

  const std::string& s_;
  size_t pos_ = 0;
};

bool InRange(const CivilTime& t) {
  static constexpr int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return t.month >= 1 && t.month <= 12 && t.day >= 1 &&
         t.day <= kDays[t.month - 1] + ((t.month == 2 && IsLeap(t.year)) ? 1 : 0) && t.hour <= 24 &&
         t.minute <= 59 && t.second < 61;
}

// The standard and gregorian calendars are Julian before 1582-10-15, which is refused; the
// proleptic Gregorian calendar takes any date; other calendars are refused.
Status CheckCalendar(const std::string& calendar, const CivilTime& t, const std::string& text,
                     const std::string& where) {
  const std::string cal = NormalizedUnit(calendar);
  if (cal.empty() || cal == "standard" || cal == "gregorian") {
    if (t.year < 1582 || (t.year == 1582 && (t.month < 10 || (t.month == 10 && t.day < 15)))) {
      return InvalidArgument(
          "%s: reference time '%s' falls before 1582-10-15, where the '%s' calendar is Julian; "
          "only Gregorian dates are supported",
          where, text, cal.empty() ? "standard" : cal);
    }
  } else if (cal != "proleptic_gregorian") {
    return InvalidArgument(
        "%s: calendar '%s' is not supported; use standard, gregorian or proleptic_gregorian", where,
        calendar);
  }
  return absl::OkStatus();
}

}  // namespace

int64_t DaysFromCivil(int64_t y, int64_t m, int64_t d) {
  y -= m <= 2 ? 1 : 0;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t doy = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

StatusOr<CfTimeUnits> ParseCfTimeUnits(const std::string& units, const std::string& calendar,
                                       const std::string& where) {
  const std::string u = NormalizedUnit(units);
  const size_t since = u.find(" since ");
  if (since == std::string::npos) {
    return InvalidArgument(
        "%s: time units '%s' are not '<seconds|minutes|hours|days> since <date>'", where, units);
  }
  const std::string unit = u.substr(0, since);
  const std::optional<double> seconds_per_unit = SecondsPerUnit(unit);
  if (!seconds_per_unit) {
    return InvalidArgument(
        "%s: time unit '%s' (in '%s') is not supported; use seconds, minutes, hours or days", where,
        unit, units);
  }
  const std::string s = u.substr(since + 7);
  CivilTime t;
  if (!ReferenceTimeParser(s).Parse(&t) || !InRange(t)) {
    return InvalidArgument("%s: cannot read the reference time '%s' in time units '%s'", where, s,
                           units);
  }
  if (Status c = CheckCalendar(calendar, t, s, where); !c.ok()) return c;
  CfTimeUnits out;
  out.seconds_per_unit = *seconds_per_unit;
  out.reference_epoch_seconds = double(DaysFromCivil(t.year, t.month, t.day)) * 86400.0 +
                                double(t.hour * 3600 + t.minute * 60) + t.second - t.offset_seconds;
  return out;
}

}  // namespace wxroute
