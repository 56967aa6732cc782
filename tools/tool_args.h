// The command line of every tool: positional arguments, --flag and --name value options (a
// short alias such as -o may stand for one), numbers read whole and range-checked. roslaunch's
// own arguments (__name:=, __log:=) are passed over, so that a tool can run as a launch file's
// node. A wrong
// option, a missing value, a number that is not one or out of range prints the usage and exits
// with 2; --help and -h print it and exit with 0. Header-only.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace scanner {
namespace tools {

class ToolArgs {
 public:
  // flags: names without a value; options: names with one; aliases: "-o" -> "output".
  ToolArgs(int argc, char** argv, std::string usage, const std::set<std::string>& flags,
           const std::set<std::string>& options,
           const std::map<std::string, std::string>& aliases = {})
      : usage_(std::move(usage)), name_(argc > 0 ? argv[0] : "tool") {
    const size_t slash = name_.find_last_of('/');
    if (slash != std::string::npos) name_ = name_.substr(slash + 1);
    for (int i = 1; i < argc; ++i) {
      std::string arg = argv[i];
      if (arg.rfind("__", 0) == 0) continue;
      if (arg == "-h" || arg == "--help") {
        std::printf("%s", usage_.c_str());
        std::exit(0);
      }
      if (const auto alias = aliases.find(arg); alias != aliases.end()) {
        arg = "--" + alias->second;
      }
      if (arg.rfind("--", 0) != 0) {
        if (arg.size() > 1 && arg[0] == '-' && !isNumber(arg)) fail("unknown option " + arg);
        positional_.push_back(arg);
        continue;
      }
      arg = arg.substr(2);
      std::string inline_value;
      const size_t eq = arg.find('=');
      const bool has_inline = eq != std::string::npos;
      if (has_inline) {
        inline_value = arg.substr(eq + 1);
        arg = arg.substr(0, eq);
      }
      if (flags.count(arg)) {
        if (has_inline) fail("--" + arg + " takes no value");
        values_[arg].push_back("");
      } else if (options.count(arg)) {
        if (has_inline) {
          values_[arg].push_back(inline_value);
        } else {
          if (i + 1 >= argc) fail("--" + arg + " needs a value");
          values_[arg].push_back(argv[++i]);
        }
      } else {
        fail("unknown option --" + arg);
      }
    }
  }

  bool has(const std::string& key) const { return values_.count(key) > 0; }
  std::string get(const std::string& key) const {
    if (!has(key)) fail("--" + key + " is required");
    return values_.at(key).back();
  }
  std::string get(const std::string& key, const std::string& fallback) const {
    return has(key) ? values_.at(key).back() : fallback;
  }
  std::vector<std::string> all(const std::string& key) const {
    return has(key) ? values_.at(key) : std::vector<std::string>{};
  }
  // A number in [lo, hi], or the fallback when the option is absent.
  double number(const std::string& key, double fallback, double lo = -1e300,
                double hi = 1e300) const {
    if (!has(key)) return fallback;
    const std::string text = get(key);
    char* end = nullptr;
    errno = 0;
    const double value = std::strtod(text.c_str(), &end);
    if (end == text.c_str() || *end != '\0' || errno == ERANGE) {
      fail("--" + key + " must be a number, not " + text);
    }
    if (value < lo || value > hi) fail("--" + key + " is " + text + "; it must lie in " + range(lo, hi));
    return value;
  }
  // A whole number in [lo, hi] (2.7 is an error, not 2), or the fallback when absent.
  int integer(const std::string& key, int fallback, int lo, int hi) const {
    if (!has(key)) return fallback;
    const std::string text = get(key);
    char* end = nullptr;
    errno = 0;
    const long value = std::strtol(text.c_str(), &end, 10);
    if (end == text.c_str() || *end != '\0' || errno == ERANGE) {
      fail("--" + key + " must be a whole number, not " + text);
    }
    if (value < lo || value > hi) fail("--" + key + " is " + text + "; it must lie in " + range(lo, hi));
    return static_cast<int>(value);
  }
  const std::vector<std::string>& positional() const { return positional_; }
  const std::string& name() const { return name_; }

  [[noreturn]] void fail(const std::string& message) const {
    std::fprintf(stderr, "%s\n%s: %s\n", usage_.c_str(), name_.c_str(), message.c_str());
    std::exit(2);
  }

 private:
  static bool isNumber(const std::string& text) {
    char* end = nullptr;
    std::strtod(text.c_str(), &end);
    return end != text.c_str() && *end == '\0';
  }
  template <class T>
  static std::string range(T lo, T hi) {
    std::ostringstream s;
    s << "[" << lo << ", " << hi << "]";
    return s.str();
  }

  std::string usage_;
  std::string name_;
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positional_;
};

}  // namespace tools
}  // namespace scanner
