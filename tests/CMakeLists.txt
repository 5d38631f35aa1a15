# Shared test helpers (temporary folders, ../shared lookup).
add_library(ecml_testing INTERFACE)
target_include_directories(ecml_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

ecml_module_tests(core)
ecml_module_tests(io)
ecml_module_tests(geo)
ecml_module_tests(bev DEPS ecml_io)
ecml_module_tests(sim)
ecml_module_tests(model)
ecml_module_tests(search)
ecml_module_tests(localize)
ecml_module_tests(track)
ecml_module_tests(train DEPS ecml_sim)
ecml_module_tests(report)
ecml_module_tests(eval DEPS ecml_sim)
ecml_module_tests(protocol DEPS ecml_sim ecml_geo)

# The command-line tests run the built `ecml` binary on real files (tests/apps/), so they (and
# the library tests that start it as a process: train's group and fault tests, eval's CLI test)
# depend on the ecml target and never meet a stale or missing binary.
file(GLOB app_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*_test.cpp)
ecml_test(ecml_apps_tests SOURCES ${app_test_sources} DEPS ecml_model ecml_geo ecml_io ecml_testing)
target_precompile_headers(ecml_apps_tests PRIVATE <torch/torch.h>)
add_dependencies(ecml_apps_tests ecml)
add_dependencies(ecml_train_tests ecml)
add_dependencies(ecml_eval_tests ecml)

# The config parser and model spec without LibTorch, as fuzz/ builds them (tests/torch_free/).
ecml_test(ecml_torch_free_tests
          SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/torch_free/shipped_configs_test.cpp
                  ${PROJECT_SOURCE_DIR}/src/ecml/model/model_spec.cpp
                  ${PROJECT_SOURCE_DIR}/src/ecml/train/train_config.cpp
          DEPS ecml_core ecml_io ecml_geo ecml_bev yaml-cpp nlohmann_json::nlohmann_json)

# The repository's own tools (scripts/): run on scratch repositories and files, no build needed.
add_test(NAME Scripts.KeepCheckpoint
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/keep_checkpoint_test.sh
                 ${PROJECT_SOURCE_DIR}/scripts/keep_checkpoint.sh)
# Every path the README names resolves.
add_test(NAME Scripts.ReadmeLinks
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/readme_links_test.sh ${PROJECT_SOURCE_DIR})
# No tracked file but CHANGELOG.md speaks of work sessions or issue numbers.
add_test(NAME Scripts.NoDevelopmentHistory
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/no_history_test.sh ${PROJECT_SOURCE_DIR})

# The Python module (python/) under pytest: the demo scene against the CLI, hostile input.
if(ECML_PYTHON)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest, numpy" RESULT_VARIABLE ecml_no_pytest OUTPUT_QUIET ERROR_QUIET)
  if(ecml_no_pytest)
    message(WARNING "python3-pytest or python3-numpy missing: the Python module's tests are not registered")
  else()
    add_test(NAME Python.Bindings
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(Python.Bindings PROPERTIES TIMEOUT 900
                         ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;ECML_BIN=${PROJECT_BINARY_DIR}/ecml")
  endif()
endif()
