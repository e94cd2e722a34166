// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/redaction.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace aonav::llm {

namespace {

bool isWordChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_'; }

// Where a credential value ends: whitespace, quotes, escapes and the delimiters of headers, JSON
// and query strings.
bool endsValue(char c) {
  if (std::isspace(static_cast<unsigned char>(c)) != 0) return true;
  switch (c) {
    case '"': case '\'': case '\\': case ',': case '&': case ';': case '}': case ']': case ')': case '<': case '>':
      return true;
    default:
      return false;
  }
}

bool isHex(char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; }

// The value token starting at `i`; [i, end) with end == i when there is none. JSON escapes inside
// a token ("\/" and "\u002d", as JSON encoders write a key's characters) do not end it.
size_t valueEnd(const std::string& text, size_t i) {
  while (i < text.size()) {
    if (text[i] == '\\' && i + 1 < text.size() && text[i + 1] == '/') {
      i += 2;
    } else if (text[i] == '\\' && i + 5 < text.size() && text[i + 1] == 'u' && isHex(text[i + 2]) &&
               isHex(text[i + 3]) && isHex(text[i + 4]) && isHex(text[i + 5])) {
      i += 6;
    } else if (endsValue(text[i])) {
      break;
    } else {
      ++i;
    }
  }
  return i;
}

// `text` as a JSON encoder writes it inside a string: '"' and '\\' escaped, control bytes as \n,
// \t... or \u00xx (nlohmann and Python write these; other bytes are kept).
std::string jsonEscaped(const std::string& text) {
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      default:
        if (u < 0x20) {
          out += std::string("\\u00") + kHex[u >> 4] + kHex[u & 15];
        } else {
          out += c;
        }
    }
  }
  return out;
}

// The forms in which a secret appears in text: as is; JSON-escaped once and twice (a body quoted
// in an error that is itself written as JSON), also with "/" as "\/"; every punctuation character
// as "\u00xx" in either case; percent-encoded in either case, a space also as "+".
std::vector<std::string> spellingsOf(const std::string& secret) {
  static const char* kHex = "0123456789abcdef";
  static const char* kHexUpper = "0123456789ABCDEF";
  std::string lower_u, upper_u, percent, percent_lower, form;
  for (const char c : secret) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u) != 0) {
      lower_u += c;
      upper_u += c;
      percent += c;
      percent_lower += c;
      form += c;
    } else {
      lower_u += std::string("\\u00") + kHex[u >> 4] + kHex[u & 15];
      upper_u += std::string("\\u00") + kHexUpper[u >> 4] + kHexUpper[u & 15];
      const std::string encoded = std::string("%") + kHexUpper[u >> 4] + kHexUpper[u & 15];
      percent += encoded;
      percent_lower += std::string("%") + kHex[u >> 4] + kHex[u & 15];
      form += c == ' ' ? std::string("+") : encoded;
    }
  }
  auto slashEscaped = [](const std::string& text) {
    std::string out;
    for (const char c : text) out += c == '/' ? std::string("\\/") : std::string(1, c);
    return out;
  };
  const std::string json = jsonEscaped(secret);
  std::vector<std::string> forms{secret,         json,    jsonEscaped(json), slashEscaped(secret), slashEscaped(json),
                                 lower_u,        upper_u, percent,           percent_lower,        form};
  std::sort(forms.begin(), forms.end());
  forms.erase(std::unique(forms.begin(), forms.end()), forms.end());
  return forms;
}

// The user information of every URL ("scheme://USER:PASSWORD@host"): a password, or a token given
// as the user name, e.g. "https://TOKEN@host". [begin, end) ranges, the '@' left out.
void userInfoRanges(const std::string& text, std::vector<std::pair<size_t, size_t>>& ranges) {
  for (size_t at = text.find("://"); at != std::string::npos; at = text.find("://", at + 3)) {
    const size_t begin = at + 3;
    size_t end = begin, last_at = std::string::npos;
    while (end < text.size() && text[end] != '/' && text[end] != '?' && text[end] != '#' && !endsValue(text[end])) {
      if (text[end] == '@') last_at = end;
      ++end;
    }
    if (last_at != std::string::npos && last_at > begin) ranges.emplace_back(begin, last_at);
  }
}

bool startsWithAt(const std::string& lower, size_t at, const char* word) {
  const std::string w(word);
  return lower.compare(at, w.size(), w) == 0;
}

}  // namespace

std::string redactCredentials(const std::string& text, const std::vector<std::string>& secrets) {
  std::vector<std::pair<size_t, size_t>> ranges;
  for (const std::string& secret : secrets) {
    if (secret.size() < 4) continue;
    for (const std::string& form : spellingsOf(secret)) {
      for (size_t at = text.find(form); at != std::string::npos; at = text.find(form, at + form.size())) {
        ranges.emplace_back(at, at + form.size());
      }
    }
  }
  std::string lower(text);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  // Fields whose value is a credential, in header, JSON or query form.
  static const std::array<const char*, 6> kFields = {"authorization", "x-goog-api-key", "x-api-key", "api-key",
                                                     "api_key", "apikey"};
  auto redactValueAfter = [&](size_t i, bool allow_scheme) {
    if (allow_scheme) {
      for (const char* scheme : {"bearer", "basic", "token"}) {
        const size_t n = std::char_traits<char>::length(scheme);
        if (startsWithAt(lower, i, scheme) && i + n < text.size() && (text[i + n] == ' ' || text[i + n] == '\t')) {
          i += n;
          while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
          break;
        }
      }
    }
    if (text.compare(i, std::char_traits<char>::length(kRedacted), kRedacted) == 0) return;  // redacted before
    const size_t end = valueEnd(text, i);
    if (end > i) ranges.emplace_back(i, end);
  };
  for (const char* field : kFields) {
    const size_t n = std::char_traits<char>::length(field);
    for (size_t at = lower.find(field); at != std::string::npos; at = lower.find(field, at + n)) {
      if (at > 0 && isWordChar(text[at - 1])) continue;
      size_t i = at + n;
      if (i < text.size() && isWordChar(text[i])) continue;
      // Closing quotes/escapes, blanks, then exactly one ':' or '=', blanks and opening quotes.
      int separators = 0;
      while (i < text.size() && separators <= 1) {
        const char c = text[i];
        if (c == ':' || c == '=') {
          ++separators;
        } else if (c != ' ' && c != '\t' && c != '"' && c != '\'' && c != '\\') {
          break;
        }
        ++i;
      }
      if (separators != 1) continue;
      redactValueAfter(i, true);
    }
  }
  // "Bearer <token>" wherever it stands, and key=<value> query parameters.
  for (size_t at = lower.find("bearer "); at != std::string::npos; at = lower.find("bearer ", at + 7)) {
    if (at > 0 && isWordChar(text[at - 1])) continue;
    size_t i = at + 7;
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
    redactValueAfter(i, false);
  }
  for (const char* parameter : {"key=", "token=", "access_token=", "password=", "secret="}) {
    const size_t n = std::char_traits<char>::length(parameter);
    for (size_t at = lower.find(parameter); at != std::string::npos; at = lower.find(parameter, at + n)) {
      if (at > 0 && isWordChar(text[at - 1])) continue;
      redactValueAfter(at + n, false);
    }
  }
  userInfoRanges(text, ranges);
  if (ranges.empty()) return text;
  std::sort(ranges.begin(), ranges.end());
  std::string out;
  out.reserve(text.size());
  size_t written = 0;
  for (size_t k = 0; k < ranges.size();) {
    size_t begin = ranges[k].first;
    size_t end = ranges[k].second;
    for (++k; k < ranges.size() && ranges[k].first <= end; ++k) end = std::max(end, ranges[k].second);
    begin = std::max(begin, written);
    out.append(text, written, begin - written);
    out += kRedacted;
    written = end;
  }
  out.append(text, written, std::string::npos);
  return out;
}

bool looksLikeKey(const std::string& name) {
  for (const char* prefix : {"sk-", "sk_", "AIza", "gsk_", "xai-", "Bearer", "bearer"}) {
    if (name.rfind(prefix, 0) == 0) return true;
  }
  if (name.size() > 64) return true;
  if (name.size() < 20) return false;
  // Variable names are words (OPENAI_API_KEY, azure_key_westeurope2); keys are random: digits
  // among letters, the character class changing often, many distinct characters.
  // Separators (_ -) do not count as changes: "API_KEY_V2" changes once.
  auto kind = [](unsigned char c) { return std::isdigit(c) ? 0 : std::islower(c) ? 1 : std::isupper(c) ? 2 : 3; };
  bool digit = false;
  int changes = 0;
  int previous = -1;
  std::array<int, 256> counts{};
  for (const char c : name) {
    const auto u = static_cast<unsigned char>(c);
    digit = digit || std::isdigit(u) != 0;
    const int k = kind(u);
    if (k != 3) {
      if (previous >= 0 && k != previous) ++changes;
      previous = k;
    }
    ++counts[u];
  }
  double entropy = 0.0;
  for (const int count : counts) {
    if (count == 0) continue;
    const double p = static_cast<double>(count) / static_cast<double>(name.size());
    entropy -= p * std::log2(p);
  }
  return digit && changes >= 6 && entropy >= 3.5;
}

}  // namespace aonav::llm
