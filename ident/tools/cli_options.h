// Command-line options for Stride's programs (stride, stride-viewer) on CLI11: numbers read by
// Stride's own strict parsers (the whole word, finite) and checked, with one message form,
// "--NAME: expects WHAT, got 'VALUE'".
#ifndef STRIDE_IDENT_TOOLS_CLI_OPTIONS_H_
#define STRIDE_IDENT_TOOLS_CLI_OPTIONS_H_

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace stride_cli {

inline bool ParseInt(const std::string& s, int* v) {
  char* end = nullptr;
  const long x = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || x < -1000000 || x > 1000000) return false;
  *v = static_cast<int>(x);
  return true;
}

inline bool ParseDouble(const std::string& s, double* v) {
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return !s.empty() && *end == '\0' && std::isfinite(*v);
}

// An option whose value Stride's own strict parser reads (ParseDouble or ParseInt: the whole
// word, finite) and `ok` checks; otherwise CLI11 reports "--NAME: expects EXPECTS, got 'V'".
inline CLI::Option* AddDouble(CLI::App* app, const std::string& name, double* value,
                              std::function<bool(double)> ok, const std::string& expects,
                              const std::string& help, const std::string& type = "X") {
  return app
      ->add_option_function<std::string>(
          name, [value](const std::string& s) { ParseDouble(s, value); }, help)
      ->check(CLI::Validator(
          [ok, expects](std::string& s) {
            double x = 0;
            return ParseDouble(s, &x) && ok(x) ? std::string()
                                               : "expects " + expects + ", got '" + s + "'";
          },
          ""))
      ->type_name(type);
}

inline CLI::Option* AddInt(CLI::App* app, const std::string& name, int* value,
                           std::function<bool(int)> ok, const std::string& expects,
                           const std::string& help, const std::string& type = "N") {
  return app
      ->add_option_function<std::string>(
          name, [value](const std::string& s) { ParseInt(s, value); }, help)
      ->check(CLI::Validator(
          [ok, expects](std::string& s) {
            int x = 0;
            return ParseInt(s, &x) && ok(x) ? std::string()
                                            : "expects " + expects + ", got '" + s + "'";
          },
          ""))
      ->type_name(type);
}

// A repeatable option of comma lists (e.g. "--order sp=8,spine=6 --order left_leg=12"): every
// item must pass `ok`, else CLI11 reports "--NAME: expects EXPECTS, got 'ITEM'"; `apply` then
// hears the items in the order given.
inline CLI::Option* AddItemLists(CLI::App* app, const std::string& name,
                                 std::function<bool(const std::string&)> ok,
                                 std::function<void(const std::string&)> apply,
                                 const std::string& expects, const std::string& help,
                                 const std::string& type) {
  auto items_of = [](const std::string& list) {
    std::vector<std::string> items;
    std::string item;
    for (std::istringstream in(list); std::getline(in, item, ',');) items.push_back(item);
    return items;
  };
  return app
      ->add_option_function<std::vector<std::string>>(
          name,
          [apply, items_of](const std::vector<std::string>& lists) {
            for (const std::string& list : lists)
              for (const std::string& item : items_of(list)) apply(item);
          },
          help)
      ->check(CLI::Validator(
          [ok, expects, items_of](std::string& list) {
            for (const std::string& item : items_of(list))
              if (!ok(item)) return "expects " + expects + ", got '" + item + "'";
            return std::string();
          },
          ""))
      ->type_name(type)
      ->expected(1)
      ->allow_extra_args(false)  // one list per use: the clips after it stay positional
      ->take_all();
}

// One of a few words.
inline CLI::Option* AddChoice(CLI::App* app, const std::string& name, std::string* value,
                              const std::vector<std::string>& words, const std::string& help) {
  std::string list;
  for (const std::string& w : words) list += (list.empty() ? "" : "|") + w;
  return app->add_option(name, *value, help)
      ->check(CLI::Validator(
          [words, list](std::string& s) {
            return std::find(words.begin(), words.end(), s) != words.end()
                       ? std::string()
                       : "expects " + list + ", got '" + s + "'";
          },
          ""))
      ->type_name(list);
}

}  // namespace stride_cli

#endif  // STRIDE_IDENT_TOOLS_CLI_OPTIONS_H_
