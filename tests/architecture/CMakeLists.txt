# The rules of docs/architecture.md: one table in test_layering.py, checked on CMake's own
# target graph and on every include of the product source; the page names every part.
if(EXISTS /usr/bin/python3)
  set(HB_ARCH_PYTHON /usr/bin/python3)
else()
  set(HB_ARCH_PYTHON python3)
endif()
add_test(NAME Architecture.Layering
         COMMAND ${HB_ARCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_layering.py
                 --source-dir ${PROJECT_SOURCE_DIR} --cmake ${CMAKE_COMMAND})
# The check can fail: violations planted in a copy of the tree are reported, and only those.
add_test(NAME Architecture.LayeringFailsOnAPlantedViolation
         COMMAND ${HB_ARCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_layering.py
                 --source-dir ${PROJECT_SOURCE_DIR} --cmake ${CMAKE_COMMAND} --plant)
add_test(NAME Architecture.DocsNameEveryPart
         COMMAND ${HB_ARCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_docs.py
                 --source-dir ${PROJECT_SOURCE_DIR} --cmake ${CMAKE_COMMAND})
set_tests_properties(Architecture.Layering Architecture.LayeringFailsOnAPlantedViolation
                     Architecture.DocsNameEveryPart PROPERTIES TIMEOUT 300)
# No part outgrows the others, no file a screenful of screens.
add_test(NAME Architecture.PartsStaySmall
         COMMAND ${HB_ARCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_sizes.py
                 --source-dir ${PROJECT_SOURCE_DIR})
# One naming convention for test files, test_<what>.cpp; the check is seen to fail too.
add_test(NAME Architecture.TestFilesHaveOneName
         COMMAND ${HB_ARCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_names.py
                 --source-dir ${PROJECT_SOURCE_DIR})
add_test(NAME Architecture.TestFileNamesFailOnAPlantedOne
         COMMAND ${HB_ARCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_names.py
                 --source-dir ${PROJECT_SOURCE_DIR} --plant)
# The commands the README and docs/ show, run on the simulated bench, print what the pages
# show (the pages drift as the program's output changes); the check is seen to fail too.
add_test(NAME Architecture.DocCommandsPrintWhatThePagesShow
         COMMAND ${HB_ARCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_doc_commands.py
                 --source-dir ${PROJECT_SOURCE_DIR} --bench $<TARGET_FILE:bench>)
add_test(NAME Architecture.DocCommandsFailOnAChangedLine
         COMMAND ${HB_ARCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_doc_commands.py
                 --source-dir ${PROJECT_SOURCE_DIR} --bench $<TARGET_FILE:bench> --plant)
set_tests_properties(Architecture.DocCommandsPrintWhatThePagesShow
                     Architecture.DocCommandsFailOnAChangedLine PROPERTIES TIMEOUT 120)
