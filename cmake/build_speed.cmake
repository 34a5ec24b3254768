# Build speed: what lets ccache serve a build from another folder's (docs/install.md, "Build
# speed").

# Relocatable paths: the source folder is written as "." in the debug information and in
# __FILE__ (GoogleTest's failure messages). Together with CCACHE_BASEDIR, which makes the
# paths on the command line relative (scripts/build.sh), an object compiled in one clone is
# then the same as in any other, and ccache, which stops hashing the working directory when
# it is mapped like this, serves it to a clone in another folder.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-fdebug-prefix-map=${PROJECT_SOURCE_DIR}=.
                      -fmacro-prefix-map=${PROJECT_SOURCE_DIR}=.)
endif()
