// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/redaction.hpp"

#include <cctype>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/llm/llm_client.hpp"

namespace aonav::llm {
namespace {

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(RedactCredentials, EchoedHeadersLoseTheirValues) {
  const std::string echoed =
      "you sent:\nAuthorization: Bearer sk-live-AbC123xyz\nx-goog-api-key: AIzaSyAbC123\nX-Api-Key: 00ff11ee\n"
      "Content-Type: application/json\n";
  const std::string out = redactCredentials(echoed);
  for (const char* secret : {"sk-live-AbC123xyz", "AIzaSyAbC123", "00ff11ee"}) EXPECT_FALSE(has(out, secret)) << out;
  EXPECT_TRUE(has(out, "Authorization: Bearer [REDACTED]")) << out;
  EXPECT_TRUE(has(out, "x-goog-api-key: [REDACTED]")) << out;
  EXPECT_TRUE(has(out, "Content-Type: application/json")) << "other headers are kept";
}

TEST(RedactCredentials, JsonFieldsEscapedJsonAndQueryParameters) {
  const std::string json = R"({"error": {"authorization": "Bearer tok_9Qx", "x-goog-api-key":"AIzaQQ77", "api_key": "k_555"}})";
  const std::string out = redactCredentials(json);
  for (const char* secret : {"tok_9Qx", "AIzaQQ77", "k_555"}) EXPECT_FALSE(has(out, secret)) << out;
  // The same, as a JSON string inside JSON (a body quoted in an error).
  const std::string escaped = R"({"message": "{\"Authorization\": \"Bearer tok_9Qx\"}"})";
  EXPECT_FALSE(has(redactCredentials(escaped), "tok_9Qx")) << redactCredentials(escaped);
  const std::string url = "GET /v1beta/models/m:generateContent?key=AIzaSecret42&alt=json";
  EXPECT_EQ(redactCredentials(url), "GET /v1beta/models/m:generateContent?key=[REDACTED]&alt=json");
}

TEST(RedactCredentials, TheKeysValueWhereverItAppears) {
  const std::string key = "abcd-1234-efgh";
  EXPECT_EQ(redactCredentials("the service says abcd-1234-efgh is invalid (abcd-1234-efgh)", {key}),
            "the service says [REDACTED] is invalid ([REDACTED])");
  EXPECT_EQ(redactCredentials("abc", {"ab"}), "abc") << "a too-short secret is not a credential";
  EXPECT_EQ(redactCredentials("nothing here", {""}), "nothing here");
}

// JSON encoders write "/" as "\/" and may write punctuation as "\u002d"; URLs percent-encode it.
TEST(RedactCredentials, TheKeysEscapedSpellingsAndEscapedHeaderValues) {
  const std::string key = "sk-test/SECRET123";
  for (const std::string& echo : {std::string(R"({"message": "invalid key sk-test\/SECRET123"})"),
                                  std::string(R"({"message": "invalid key sk\u002dtest\u002fSECRET123"})"),
                                  std::string(R"({"message": "invalid key sk\u002Dtest\u002FSECRET123"})"),
                                  std::string("GET /x?token=sk%2Dtest%2FSECRET123")}) {
    const std::string out = redactCredentials(echo, {key});
    EXPECT_FALSE(has(out, "SECRET123")) << out;
  }
  // Without knowing the key: an escaped Bearer value is redacted whole, not up to its first "\".
  const std::string header = R"({"echo": "Authorization: Bearer abc\/SECRET456 and more"})";
  EXPECT_FALSE(has(redactCredentials(header), "SECRET456")) << redactCredentials(header);
}

TEST(RedactCredentials, RedactingTwiceChangesNothing) {
  const std::string once = redactCredentials("Authorization: Bearer sk-live-AbC123xyz; x-api-key: 00ff11ee", {});
  EXPECT_EQ(redactCredentials(once), once);
  EXPECT_TRUE(has(once, "Bearer [REDACTED];")) << once;
}

TEST(RedactCredentials, LeavesOrdinaryTextAndCassetteKeysAlone) {
  for (const std::string& text :
       {std::string(R"({"key": "5f1e9a", "response": {"text": "{\"Waypoints\": [1]}"}})"),
        std::string("the monkey=banana, a turkey: roast"), std::string("Walk to the keyboard and stop."),
        std::string("")}) {
    EXPECT_EQ(redactCredentials(text), text);
  }
}

// Issue 27: a key with '"' or '\' survived JSON-escaped ("ab\"cd") in stderr and proposal.json; a key
// is redacted by its value in every escaping, whatever its length and shape.
TEST(RedactCredentials, TheKeysValueInEveryEscapingWhateverItsShape) {
  for (const std::string& key : {std::string("ab\"cd\\efgh/ij"), std::string("plainlowercasekey"), std::string("shrt"),
                                 std::string("pass word+x&y"), std::string("tab\there")}) {
    const std::string once = nlohmann::json(key).dump();                 // "ab\"cd\\efgh/ij"
    const std::string twice = nlohmann::json(once).dump();               // as a quoted body in JSON
    std::string percent, percent_lower;
    for (const char c : key) {
      char buffer[4];
      if (std::isalnum(static_cast<unsigned char>(c)) != 0) {
        percent += c;
        percent_lower += c;
      } else {
        std::snprintf(buffer, sizeof(buffer), "%%%02X", static_cast<unsigned char>(c));
        percent += buffer;
        std::snprintf(buffer, sizeof(buffer), "%%%02x", static_cast<unsigned char>(c));
        percent_lower += buffer;
      }
    }
    for (const std::string& echo : {"invalid key " + key + ".", "{\"message\": \"invalid key " + once.substr(1),
                                    "{\"error\": " + twice + "}", "GET /v1?q=" + percent + "&x=1",
                                    "GET /v1?q=" + percent_lower + "&x=1"}) {
      const std::string out = redactCredentials(echo, {key});
      EXPECT_TRUE(has(out, kRedacted)) << "key " << key << ": " << out;
      EXPECT_FALSE(has(out, key)) << out;
      EXPECT_FALSE(has(out, once.substr(1, once.size() - 2))) << out;
    }
  }
}

TEST(RedactCredentials, TheUserInformationOfAUrlAndCredentialQueryParameters) {
  EXPECT_EQ(redactCredentials("base_url: https://alice:s3cret@llm.example.com/v1"),
            "base_url: https://[REDACTED]@llm.example.com/v1");
  EXPECT_EQ(redactCredentials("\"base_url\": \"http://ghp_Token123@host:8080/v1?x=1\""),
            "\"base_url\": \"http://[REDACTED]@host:8080/v1?x=1\"");
  EXPECT_EQ(redactCredentials("https://host/v1?api_key=abc123&token=t0k&access_token=a1&password=pw&secret=s"),
            "https://host/v1?api_key=[REDACTED]&token=[REDACTED]&access_token=[REDACTED]&password=[REDACTED]&"
            "secret=[REDACTED]");
  // Not credentials: a URL without user information, an e-mail address, a path, max_tokens=.
  for (const std::string& text : {std::string("http://127.0.0.1:8000/v1/chat/completions?alt=json"),
                                  std::string("mail me at a@b.org"), std::string("https://host/a@b"),
                                  std::string("/data/scene_datasets/mp3d/17DRP5sHb8/17DRP5sHb8.glb"),
                                  std::string("max_tokens=1024 num_tokens=3")}) {
    EXPECT_EQ(redactCredentials(text), text);
  }
}

TEST(LooksLikeKey, KeysAreNotVariableNames) {
  for (const char* key : {"sk-proj-abc", "AIzaSyA-1234", "gsk_abcdef", "q7Zr2Lx9Vb4NcT1mZ8sKe3Hw5Jd0Pf6A",
                          "3f9a8b7c6d5e4f3a2b1c0d9e8f7a6b5c"}) {
    EXPECT_TRUE(looksLikeKey(key)) << key;
  }
  for (const char* name : {"OPENAI_API_KEY", "GEMINI_API_KEY", "AONAV_TEST_KEY", "azure_openai_api_key_westeurope2",
                           "MY_COMPANY_PRODUCTION_OPENAI_API_KEY_V2", ""}) {
    EXPECT_FALSE(looksLikeKey(name)) << name;
  }
}

TEST(ValidateKeyVariableName, RefusesAPastedKeyWithoutEchoingIt) {
  const std::string key = "sk-proj-9fQ2xLr7Vb4NcT1mZ8sKe3Hw";
  try {
    validateKeyVariableName(key, "llm.low.api_key_env");
    FAIL() << "accepted a key as a variable name";
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(has(e.what(), "llm.low.api_key_env looks like a key, not a variable name")) << e.what();
    EXPECT_FALSE(has(e.what(), "9fQ2xLr7")) << e.what();
  }
  try {
    validateKeyVariableName("MY KEY=1", "llm.high.api_key_env");
    FAIL() << "accepted a name with a space";
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(has(e.what(), "llm.high.api_key_env is not an environment variable name")) << e.what();
    EXPECT_FALSE(has(e.what(), "MY KEY")) << e.what();
  }
  EXPECT_NO_THROW(validateKeyVariableName("OPENAI_API_KEY", "llm.high.api_key_env"));
  EXPECT_NO_THROW(validateKeyVariableName("", "llm.high.api_key_env")) << "no key at all (a local server)";
}

}  // namespace
}  // namespace aonav::llm
