// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <cctype>
#include <cmath>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/llm/llm_client.hpp"
#include "aonav/llm/redaction.hpp"

namespace aonav::llm {

using nlohmann::json;

void ProviderConfig::validate(const std::string& prefix) const {
  requireParam(provider == "openai" || provider == "gemini", prefix + ".provider", provider,
               "HTTP providers are openai or gemini");
  requireParam(!base_url.empty(), prefix + ".base_url", "\"\"", "must not be empty");
  requireParam(!model.empty(), prefix + ".model", "\"\"", "must not be empty");
  requireParam(temperature >= 0 && temperature <= 2, prefix + ".temperature", temperature, "must be in [0, 2]");
  requireParam(max_tokens >= 1 && max_tokens <= 1000000, prefix + ".max_tokens", max_tokens, "must be in [1, 1000000]");
  validateKeyVariableName(api_key_env, prefix + ".api_key_env");
  retry.validate();
  for (const auto& [name, price] : prices) price.validate("llm.prices[\"" + shortPrefix(name, 80) + "\"]");
}

void ModelPrice::validate(const std::string& where) const {
  for (const auto& [key, value] : {std::pair<const char*, double>{"input_per_mtok", input_per_mtok},
                                   std::pair<const char*, double>{"output_per_mtok", output_per_mtok}}) {
    requireParam(std::isfinite(value) && value >= 0 && value <= kMaxPerMtok, where + "." + key, value,
                 "must be a finite price in [0, 1e6] USD per million tokens");
  }
}

void validateKeyVariableName(const std::string& name, const std::string& field) {
  // The value is never echoed when it may be the key itself.
  if (looksLikeKey(name)) {
    throw InvalidArgument(field + " looks like a key, not a variable name (" + std::to_string(name.size()) +
                          " characters, not printed): give the NAME of the environment variable that holds the "
                          "key, e.g. OPENAI_API_KEY");
  }
  const bool valid = !name.empty() && (std::isalpha(static_cast<unsigned char>(name[0])) != 0 || name[0] == '_') &&
                     std::all_of(name.begin(), name.end(), [](unsigned char c) { return std::isalnum(c) != 0 || c == '_'; });
  if (!name.empty() && !valid) {
    throw InvalidArgument(field + " is not an environment variable name (" + std::to_string(name.size()) +
                          " characters, not printed): letters, digits and _, not starting with a digit");
  }
}

namespace {

std::string trimSlash(std::string url) {
  while (!url.empty() && url.back() == '/') url.pop_back();
  return url;
}

class HttpLlmClient final : public LlmClient {
 public:
  HttpLlmClient(const ProviderConfig& config, std::string api_key)
      : config_(config), api_key_(std::move(api_key)), http_(config.retry) {
    config_.validate("llm");
  }

  std::string describe() const override {
    return json{{"provider", config_.provider}, {"model", config_.model}, {"temperature", config_.temperature},
                {"max_tokens", config_.max_tokens}, {"json_mode", config_.json_mode}}
        .dump();
  }

  std::vector<Expected<LlmResponse>> completeAll(const std::vector<LlmRequest>& requests) override {
    std::vector<HttpRequest> http;
    http.reserve(requests.size());
    for (const auto& r : requests) http.push_back(config_.provider == "gemini" ? gemini(r) : openai(r));
    const std::vector<HttpResult> results = http_.postAll(http);
    std::vector<Expected<LlmResponse>> out;
    out.reserve(results.size());
    for (const HttpResult& r : results) out.push_back(parse(r));
    return out;
  }

 private:
  HttpRequest openai(const LlmRequest& r) const {
    json content = json::array();
    content.push_back({{"type", "text"}, {"text", r.user}});
    for (size_t i = 0; i < r.images.size(); ++i) {
      if (i < r.image_labels.size()) content.push_back({{"type", "text"}, {"text", r.image_labels[i]}});
      json image = {{"url", "data:image/png;base64," + base64Encode(r.images[i])}};
      if (!r.image_detail.empty()) image["detail"] = r.image_detail;
      content.push_back({{"type", "image_url"}, {"image_url", image}});
    }
    json body = {{"model", config_.model},
                 {"messages", {{{"role", "system"}, {"content", r.system}}, {{"role", "user"}, {"content", content}}}},
                 {"temperature", config_.temperature},
                 {"max_tokens", config_.max_tokens}};
    if (config_.json_mode) body["response_format"] = {{"type", "json_object"}};
    HttpRequest req;
    req.url = trimSlash(config_.base_url) + "/chat/completions";
    req.headers = {"Content-Type: application/json"};
    if (!api_key_.empty()) req.headers.push_back("Authorization: Bearer " + api_key_);
    req.body = body.dump(-1, ' ', false, json::error_handler_t::replace);
    req.deadline = r.deadline;
    return req;
  }

  HttpRequest gemini(const LlmRequest& r) const {
    json parts = json::array();
    parts.push_back({{"text", r.user}});
    // Gemini has no per-image detail: LlmRequest::image_detail is not sent.
    for (size_t i = 0; i < r.images.size(); ++i) {
      if (i < r.image_labels.size()) parts.push_back({{"text", r.image_labels[i]}});
      parts.push_back({{"inline_data", {{"mime_type", "image/png"}, {"data", base64Encode(r.images[i])}}}});
    }
    json generation = {{"temperature", config_.temperature}, {"maxOutputTokens", config_.max_tokens}};
    if (config_.json_mode) generation["responseMimeType"] = "application/json";
    const json body = {{"contents", {{{"role", "user"}, {"parts", parts}}}},
                       {"systemInstruction", {{"parts", {{{"text", r.system}}}}}},
                       {"generationConfig", generation}};
    HttpRequest req;
    req.url = trimSlash(config_.base_url) + "/models/" + config_.model + ":generateContent";
    req.headers = {"Content-Type: application/json"};
    if (!api_key_.empty()) req.headers.push_back("x-goog-api-key: " + api_key_);
    req.body = body.dump(-1, ' ', false, json::error_handler_t::replace);
    req.deadline = r.deadline;
    return req;
  }

  std::string redact(const std::string& text) const { return redactCredentials(text, {api_key_}); }

  // Every message and answer leaves the client as valid UTF-8: a server's body (or the parser's
  // quote of it) may hold any bytes, and a row holding them could not be written as JSON, which
  // ended the whole run instead of this one call.
  Expected<LlmResponse> parse(const HttpResult& r) const {
    Expected<LlmResponse> out = parseUnchecked(r);
    if (!out) return Error{out.error().code, validUtf8(out.error().message)};
    out.value().text = validUtf8(out.value().text);
    return out;
  }

  Expected<LlmResponse> parseUnchecked(const HttpResult& r) const {
    if (!r.ok()) {
      std::string detail = redact(r.error);
      // Servers echo requests (headers included) in error bodies: redacted whole, then cut.
      if (!r.body.empty()) detail += ": " + shortPrefix(validUtf8(redact(r.body)), 200);
      const std::string code = r.failure == "deadline"    ? "deadline"
                               : r.failure == "too_large" ? "response_too_large"
                               : r.status == 429          ? "rate_limited"
                               : r.status == 0            ? "transport"
                                                          : "http_error";
      return Error{code, detail + " after " + std::to_string(r.attempts) + " attempt(s)"};
    }
    LlmResponse out;
    out.latency_s = r.seconds;
    out.attempts = r.attempts;
    try {
      requireJsonNesting(r.body, "the answer body");
      const json doc = json::parse(r.body);
      if (config_.provider == "gemini") {
        const json& candidates = doc.at("candidates");
        if (candidates.empty()) return Error{"empty_answer", "no candidates in the Gemini answer"};
        for (const json& part : candidates[0].at("content").at("parts")) {
          if (part.contains("text")) out.text += part["text"].get<std::string>();
        }
        if (doc.contains("usageMetadata")) {
          out.input_tokens = doc["usageMetadata"].value("promptTokenCount", 0L);
          out.output_tokens = doc["usageMetadata"].value("candidatesTokenCount", 0L);
        }
      } else {
        const json& choices = doc.at("choices");
        if (choices.empty()) return Error{"empty_answer", "no choices in the answer"};
        const json& content = choices[0].at("message").at("content");
        out.text = content.is_string() ? content.get<std::string>() : std::string();
        if (doc.contains("usage")) {
          out.input_tokens = doc["usage"].value("prompt_tokens", 0L);
          out.output_tokens = doc["usage"].value("completion_tokens", 0L);
        }
      }
    } catch (const json::exception& e) {
      return Error{"malformed_body", std::string("unreadable answer body: ") + shortPrefix(redact(e.what()), 200)};
    } catch (const InvalidArgument& e) {
      return Error{"malformed_body", std::string("unreadable answer body: ") + shortPrefix(e.what(), 200)};
    }
    out.text = redact(out.text);
    const auto price = config_.prices.find(config_.model);
    if (price != config_.prices.end()) {
      out.cost = (out.input_tokens * price->second.input_per_mtok + out.output_tokens * price->second.output_per_mtok) / 1e6;
    }
    return out;
  }

  ProviderConfig config_;
  std::string api_key_;
  HttpClient http_;
};

}  // namespace

std::unique_ptr<LlmClient> makeHttpLlmClient(const ProviderConfig& config, const std::string& api_key) {
  return std::make_unique<HttpLlmClient>(config, api_key);
}

}  // namespace aonav::llm
