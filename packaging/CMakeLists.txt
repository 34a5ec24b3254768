# Installation (`cmake --install BUILD [--prefix P]`) and the Debian package (`cpack -G DEB`
# in BUILD). What goes where is in docs/install.md. Only the program, its central-store
# module and its data are installed: no libraries to link, headers, tests or benchmarks.
set(HB_PACKAGE helmholtz-bench)
set(HB_DATA_DIR share/${HB_PACKAGE})
set(HB_DOC_DIR share/doc/${HB_PACKAGE})
set(HB_MAN_DIR share/man/man1)
set(HB_COMPLETION_DIR share/bash-completion/completions)

install(TARGETS bench RUNTIME DESTINATION bin)
# Where the program looks for it: bin/../lib/helmholtz-bench (app/src/central_module.cpp).
install(TARGETS hb_central LIBRARY DESTINATION lib/${HB_PACKAGE})

file(GLOB HB_RECIPES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/recipes/*.json)
install(FILES ${HB_RECIPES} DESTINATION ${HB_DATA_DIR}/recipes)

install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${HB_DOC_DIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${HB_DOC_DIR}/docs)

install(FILES bash-completion/bench DESTINATION ${HB_COMPLETION_DIR})

# The man page, from the program's own help (packaging/man/make-man.sh). help2man is not
# required to build, but without it nothing is installed in share/man, and the install
# tests (tests/install) fail saying so. The sanitizer build, which is never installed, does
# not make it: it would run the instrumented program at build time for nothing.
find_program(HB_HELP2MAN help2man)
if(HB_SANITIZE)
  message(STATUS "Sanitizer build: the man page is not generated")
elseif(HB_HELP2MAN)
  set(HB_MAN ${CMAKE_CURRENT_BINARY_DIR}/man/bench.1)
  add_custom_command(
    OUTPUT ${HB_MAN} ${HB_MAN}.gz
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/man
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/man/make-man.sh ${HB_HELP2MAN} $<TARGET_FILE:bench>
            ${PROJECT_SOURCE_DIR} ${HB_MAN}
    DEPENDS bench man/make-man.sh man/commands.pl man/bench.h2m
    COMMENT "Generating the man page bench.1"
    VERBATIM)
  add_custom_target(hb_man ALL DEPENDS ${HB_MAN}.gz)
  install(FILES ${HB_MAN}.gz DESTINATION ${HB_MAN_DIR})
else()
  message(WARNING "help2man not found (Debian package help2man): the man page bench.1 is "
                  "neither built nor installed")
endif()

# The Debian package: helmholtz-bench_VERSION_ARCH.deb. Depends is derived by dpkg-shlibdeps
# (Debian package dpkg-dev; CPack also needs `file`) from what bin/bench links.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ${HB_PACKAGE})
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
if(NOT CPACK_PACKAGE_CONTACT)
  set(CPACK_PACKAGE_CONTACT "helmholtz-bench maintainers <maintainers@helmholtz-bench.invalid>")
endif()
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "automated magnetometer calibration on a Helmholtz-coil test bench")
set(CPACK_PACKAGE_DESCRIPTION
    "bench drives a three-axis Helmholtz-coil controller (Modbus) through the
field steps of a recipe, records a Honeywell HMR2300 magnetometer (serial)
for every step in SQLite, fits and validates the calibration model of Hao,
Sheng & Chen (2011) and writes a report per sensor serial. A simulated bench,
in-process or behind the real protocols, runs everything without hardware.
The recipes are in /usr/share/helmholtz-bench/recipes.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
# The build type keeps debug information; the package need not.
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SUGGESTS bash-completion)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# Only the package, not the source tree (build folders would go in).
set(CPACK_SOURCE_GENERATOR "")
include(CPack)
