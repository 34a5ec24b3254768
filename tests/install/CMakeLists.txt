# The installation, the Debian package and the bash completion (packaging/, docs/install.md).
# Each test works in its own temporary folder; they need a complete build (the man page).
#
# In the sanitizer build the installation and the package are not tested: they would hold
# the instrumented program, which is never installed or shipped (cpack would even make the
# package depend on libasan), and the sanitized run of the paper recipe is already the e2e
# tests'. The completion test runs in both builds.
set(HB_INSTALL_TEST_DIR ${CMAKE_CURRENT_SOURCE_DIR})
foreach(part tree deb)
  if(part STREQUAL tree)
    set(script test_install_tree.sh)
  else()
    set(script test_deb.sh)
  endif()
  if(HB_SANITIZE)
    add_test(NAME Install.${part}
             COMMAND sh -c "echo 'Install.${part} skipped: the sanitizer build is never installed or packaged (see tests/install/CMakeLists.txt)'; exit 77")
  else()
    add_test(NAME Install.${part}
             COMMAND bash ${HB_INSTALL_TEST_DIR}/${script} ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                     ${PROJECT_VERSION})
  endif()
  set_tests_properties(Install.${part} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()

add_test(NAME Install.completion
         COMMAND bash ${HB_INSTALL_TEST_DIR}/test_completion.sh $<TARGET_FILE:bench>
                 ${PROJECT_SOURCE_DIR}/packaging/bash-completion/bench)
set_tests_properties(Install.completion PROPERTIES TIMEOUT 300)
