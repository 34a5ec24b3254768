# Build speed: unity batches, and what lets ccache serve a build from another folder's
# (docs/install.md, "Build speed"). The product is the same with HB_UNITY_BUILD off.

# Unity builds: each target's sources are compiled in batches of HB_UNITY_BATCH_SIZE files,
# one translation unit per batch, so the heavy headers (nlohmann-json, Eigen, GoogleTest,
# Boost.Asio/Beast) are parsed and their templates instantiated once per batch instead of
# once per file. A file whose file-local helpers share a name with another file's of the same
# target is kept out of the batches (hb_no_unity below, next to its target).
option(HB_UNITY_BUILD "Compile each target's sources in batches (unity build)" ON)
set(HB_UNITY_BATCH_SIZE 8 CACHE STRING "Source files per unity batch")
if(HB_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE ${HB_UNITY_BATCH_SIZE})
endif()

# hb_no_unity(TARGET FILE...): FILEs (relative to the current source folder) of TARGET are
# compiled on their own, outside the unity batches.
function(hb_no_unity target)
  foreach(f ${ARGN})
    set_source_files_properties(${f} TARGET_DIRECTORY ${target}
                                PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
  endforeach()
endfunction()

# Relocatable paths: the source folder is written as "." in the debug information and in
# __FILE__ (GoogleTest's failure messages). Together with CCACHE_BASEDIR, which makes the
# paths on the command line relative (scripts/build.sh), an object compiled in one clone is
# then the same as in any other, and ccache, which stops hashing the working directory when
# it is mapped like this, serves it to a clone in another folder.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-fdebug-prefix-map=${PROJECT_SOURCE_DIR}=.
                      -fmacro-prefix-map=${PROJECT_SOURCE_DIR}=.)
endif()

