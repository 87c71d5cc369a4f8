// e2e_json: prints the value at a JSON pointer of a JSON document read from stdin, for the shell tests
// (no jq on the CI machine). Strings print raw, other values as compact JSON (doubles round-trip).
// Usage: e2e_json /progress/generation < job.json   (exit 1 when the pointer is absent, 2 on bad JSON)
//        e2e_json --length /history < history.json
#include <iostream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

int main(int argc, char** argv) {
  const bool length = argc == 3 && std::string(argv[1]) == "--length";
  if (argc != 2 && !length) {
    std::cerr << "usage: e2e_json [--length] POINTER < file.json\n";
    return 2;
  }
  const std::string text((std::istreambuf_iterator<char>(std::cin)), std::istreambuf_iterator<char>());
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded()) {
    std::cerr << "e2e_json: input is not JSON\n";
    return 2;
  }
  const nlohmann::json::json_pointer pointer(argv[argc - 1]);
  if (!doc.contains(pointer)) return 1;
  const nlohmann::json& value = doc.at(pointer);
  if (length) {
    std::cout << value.size() << "\n";
  } else if (value.is_string()) {
    std::cout << value.get<std::string>() << "\n";
  } else {
    std::cout << value.dump() << "\n";
  }
  return 0;
}
