llm:
  low: {provider: openai, base_url: "http://127.0.0.1:8000/v1", model: m, api_key_env: KEY}
  prices:
    gemini-1.5-pro: {input_per_mtok: 1.25, output_per_mtok: 5}
