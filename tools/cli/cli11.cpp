#include "cli/cli11.h"

#include <algorithm>
#include <cctype>
#include <sstream>
#include <stdexcept>

namespace torquelab::cli11 {
namespace {

/// CLI11's own wording, made to name the argument first as torquelab's programs always did.
std::string message(const CLI::Error& e) {
  const std::string what = e.what();
  const std::string name = e.get_name();
  if (name == "ArgumentMismatch") {  // "--rate: 1 required TEXT missing"
    const auto colon = what.find(':');
    if (colon != std::string::npos) return "option " + what.substr(0, colon) + " needs a value";
  }
  if (what.rfind("The following argument", 0) == 0) {  // ExtrasError: "... were not expected: 5 --x"
    const auto colon = what.find(": ");
    std::istringstream rest(colon == std::string::npos ? what : what.substr(colon + 2));
    std::vector<std::string> extra;
    for (std::string w; rest >> w;) extra.push_back(w);
    for (const std::string& w : extra)  // an unknown option first: it explains the rest
      if (w.size() > 1 && w[0] == '-' && !std::isdigit(static_cast<unsigned char>(w[1])) && w[1] != '.')
        return "unknown option " + w.substr(0, w.find('=')) + " (--help lists the options)";
    if (!extra.empty()) return "unexpected argument '" + extra.back() + "'";
  }
  if (name == "RequiredError") return "missing required option " + what.substr(0, what.find(' '));
  return what;
}

std::string words(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& w : v) s += (s.empty() ? "" : " ") + w;
  return s;
}

std::vector<std::string> option_names(const CLI::App& app) {
  std::vector<std::string> out;
  for (const CLI::Option* o : app.get_options()) {
    for (const std::string& l : o->get_lnames()) out.push_back("--" + l);
    for (const std::string& s : o->get_snames()) out.push_back("-" + s);
  }
  return out;
}

}  // namespace

void parse(CLI::App& app, std::vector<std::string> args) {
  std::reverse(args.begin(), args.end());  // CLI11 takes them last first
  try {
    app.parse(args);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    throw HelpShown{};
  } catch (const CLI::CallForAllHelp&) {
    std::fputs(app.help("", CLI::AppFormatMode::All).c_str(), stdout);
    throw HelpShown{};
  } catch (const CLI::ParseError& e) {
    throw std::invalid_argument(message(e));
  }
}

std::string bash_completion(const CLI::App& app, const std::string& program) {
  std::string fn = "_" + program;
  std::replace(fn.begin(), fn.end(), '-', '_');
  std::ostringstream s;
  s << "# bash completion for " << program << " (generated from its command-line definitions: " << program
    << (app.get_subcommands({}).empty() ? " --bash-completion" : " completion bash") << ")\n";
  s << fn << "() {\n"
    << "  local cur=${COMP_WORDS[COMP_CWORD]} prev=${COMP_WORDS[COMP_CWORD-1]}\n"
    << "  case $prev in\n"
    << "    *.yaml|*.lcmlog) ;;\n"
    << "    --robot|--can|--plugins|--runs|--plots|--out|--path) COMPREPLY=($(compgen -f -- \"$cur\")); return ;;\n"
    << "  esac\n";
  const auto subs = app.get_subcommands([](const CLI::App* a) { return !a->get_group().empty(); });
  if (subs.empty()) {
    s << "  COMPREPLY=($(compgen -W \"" << words(option_names(app)) << "\" -- \"$cur\"))\n";
  } else {
    std::vector<std::string> names;
    for (const CLI::App* a : subs) names.push_back(a->get_name());
    s << "  if [ \"$COMP_CWORD\" -eq 1 ]; then COMPREPLY=($(compgen -W \"" << words(names)
      << " --help\" -- \"$cur\")); "
      << "return; fi\n"
      << "  case ${COMP_WORDS[1]} in\n";
    for (const CLI::App* a : subs)
      s << "    " << a->get_name() << ") COMPREPLY=($(compgen -W \"" << words(option_names(*a))
        << "\" -- \"$cur\")) ;;\n";
    s << "  esac\n"
      << "  [ ${#COMPREPLY[@]} -eq 0 ] && COMPREPLY=($(compgen -f -- \"$cur\"))\n";
  }
  s << "}\ncomplete -F " << fn << " " << program << "\n";
  return s.str();
}

}  // namespace torquelab::cli11
