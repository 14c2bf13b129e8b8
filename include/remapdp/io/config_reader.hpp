// ConfigReader: reads model-config fields by dotted path ("unet.down_dims"), each with the error
// that names the field and what it must be. Every parser of the model configuration uses it.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "remapdp/core/error.hpp"

namespace remapdp::io {

class ConfigReader {
 public:
  explicit ConfigReader(const nlohmann::json& model) : model_(model) {}

  bool contains(const std::string& dotted) const { return find(dotted) != nullptr; }

  const nlohmann::json& at(const std::string& dotted) const {
    const nlohmann::json* node = find(dotted);
    require(node != nullptr, "model config: missing \"", dotted, "\"");
    return *node;
  }
  std::int64_t positive(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_number_integer() && v.get<std::int64_t>() >= 1, "model config: \"", dotted,
            "\" must be a positive integer, got ", v.dump());
    return v.get<std::int64_t>();
  }
  int positive_int(const std::string& dotted) const {
    const std::int64_t v = positive(dotted);
    require(v <= (std::int64_t{1} << 30), "model config: \"", dotted, "\" ", v, " is too large");
    return static_cast<int>(v);
  }
  std::vector<std::int64_t> positive_list(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_array() && !v.empty(), "model config: \"", dotted, "\" must be a non-empty list");
    std::vector<std::int64_t> out;
    for (const auto& item : v) {
      require(item.is_number_integer() && item.get<std::int64_t>() >= 1 &&
                  item.get<std::int64_t>() <= (std::int64_t{1} << 30),
              "model config: \"", dotted, "\" must hold positive integers, got ", v.dump());
      out.push_back(item.get<std::int64_t>());
    }
    return out;
  }
  std::vector<int> positive_ints(const std::string& dotted) const {
    const std::vector<std::int64_t> values = positive_list(dotted);
    return std::vector<int>(values.begin(), values.end());
  }
  double number(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_number() && std::isfinite(v.get<double>()), "model config: \"", dotted,
            "\" must be a finite number, got ", v.dump());
    return v.get<double>();
  }
  bool boolean(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_boolean(), "model config: \"", dotted, "\" must be a boolean, got ", v.dump());
    return v.get<bool>();
  }
  std::vector<std::string> strings(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_array(), "model config: \"", dotted, "\" must be a list of names");
    std::vector<std::string> out;
    for (const auto& item : v) {
      require(item.is_string() && !item.get<std::string>().empty(), "model config: \"", dotted,
              "\" must hold non-empty names, got ", v.dump());
      out.push_back(item.get<std::string>());
    }
    return out;
  }
  std::string string(const std::string& dotted) const {
    const nlohmann::json& v = at(dotted);
    require(v.is_string(), "model config: \"", dotted, "\" must be a string, got ", v.dump());
    return v.get<std::string>();
  }

 private:
  const nlohmann::json* find(const std::string& dotted) const {
    const nlohmann::json* node = &model_;
    std::size_t begin = 0;
    while (begin <= dotted.size()) {
      const std::size_t end = std::min(dotted.find('.', begin), dotted.size());
      const std::string key = dotted.substr(begin, end - begin);
      if (!node->is_object() || !node->contains(key)) return nullptr;
      node = &(*node)[key];
      begin = end + 1;
    }
    return node;
  }

  const nlohmann::json& model_;
};

}  // namespace remapdp::io
