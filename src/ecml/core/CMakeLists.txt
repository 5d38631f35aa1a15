ecml_module(core DEPS Threads::Threads)
# spdlog stays inside core/log.cpp: its compile definitions must not reach every target.
target_link_libraries(ecml_core PRIVATE spdlog::spdlog)
