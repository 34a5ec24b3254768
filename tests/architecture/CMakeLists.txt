# The dependency rules of docs/architecture.md, checked on CMake's own target graph.
if(EXISTS /usr/bin/python3)
  set(HB_ARCH_PYTHON /usr/bin/python3)
else()
  set(HB_ARCH_PYTHON python3)
endif()
add_test(NAME Architecture.Layering
         COMMAND ${HB_ARCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_layering.py
                 --source-dir ${PROJECT_SOURCE_DIR})
