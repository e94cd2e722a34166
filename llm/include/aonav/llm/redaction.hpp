// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

namespace aonav::llm {

/// What replaces a credential in text aonav writes or prints.
inline constexpr const char* kRedacted = "[REDACTED]";

/// `text` with every credential replaced by kRedacted: each of `secrets` (the configured keys'
/// values) wherever it appears, whatever its length or shape, raw, JSON-escaped (once or twice,
/// "/" also as "\/", punctuation also as "\u00xx") or percent-encoded (either case, a space also as
/// "+"); and, whatever the key, the values of `Authorization` (after a "Bearer" or "Basic" scheme
/// word), `x-goog-api-key`, `api-key`/`x-api-key` and `api_key` fields in header ("name: value"),
/// JSON ("\"name\": \"value\"") or query ("name=value") form, the token after "Bearer ", the
/// `key=`, `token=`, `access_token=`, `password=` and `secret=` query parameters and the user
/// information of URLs ("https://USER:PASSWORD@host"). Field matching is case-insensitive and
/// linear in the text's size. Secrets shorter than 4 characters are ignored (they would redact
/// ordinary words).
std::string redactCredentials(const std::string& text, const std::vector<std::string>& secrets = {});

/// True when `name` (meant as the NAME of an environment variable) looks like a credential itself:
/// a known key prefix ("sk-", "AIza", "gsk_", "xai-", "Bearer"), longer than 64 characters, or at
/// least 20 characters that look random (digits among letters, the character class changing at
/// least 6 times, at least 3.5 bits of character entropy). Such a value is never echoed.
bool looksLikeKey(const std::string& name);

}  // namespace aonav::llm
