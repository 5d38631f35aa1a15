ecml_module(io DEPS ecml_core ${LZF_LIBRARY} ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
