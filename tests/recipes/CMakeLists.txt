# The recipe JSON Schema (recipes/recipe.schema.json) against a third-party validator
# (python3-jsonschema, draft 2020-12) and against the real loader (`bench check`), one test
# per part of test_recipe_schema.py. Debian's interpreter is the one python3-jsonschema
# installs for; another python3 earlier on PATH may not have the module.
if(EXISTS /usr/bin/python3)
  set(HB_RECIPE_SCHEMA_PYTHON /usr/bin/python3)
else()
  set(HB_RECIPE_SCHEMA_PYTHON python3)
endif()
foreach(part schema shipped accepted broken semantic)
  add_test(NAME RecipeSchema.${part}
           COMMAND ${HB_RECIPE_SCHEMA_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_recipe_schema.py
                   --source-dir ${PROJECT_SOURCE_DIR} --bench $<TARGET_FILE:bench> --part ${part})
  set_tests_properties(RecipeSchema.${part} PROPERTIES TIMEOUT 300)
endforeach()
