# Turns a text file into a C++ header holding it as a raw string literal.
#   cmake -DINPUT=viewer.html -DOUTPUT=viewer_template.hpp -DNAME=kViewerTemplate -P embed.cmake
# The literal is split into chunks of at most 8000 characters (adjacent literals concatenate), so
# that no single literal exceeds a compiler's limit.
file(READ "${INPUT}" content)
string(FIND "${content}" ")regrasp_embed\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${INPUT} contains the raw-string delimiter )regrasp_embed\"")
endif()
string(LENGTH "${content}" size)
set(body "")
set(pos 0)
while(pos LESS size)
  string(SUBSTRING "${content}" ${pos} 8000 chunk)
  string(APPEND body "R\"regrasp_embed(${chunk})regrasp_embed\"\n")
  math(EXPR pos "${pos} + 8000")
endwhile()
file(WRITE "${OUTPUT}.tmp"
  "// Generated from ${INPUT} by tools/viewer/embed.cmake at build time; do not edit.\n"
  "#pragma once\n"
  "namespace regrasp::viewer {\n"
  "inline constexpr const char ${NAME}[] =\n${body};\n"
  "}  // namespace regrasp::viewer\n")
file(RENAME "${OUTPUT}.tmp" "${OUTPUT}")
