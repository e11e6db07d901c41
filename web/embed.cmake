# Turns a page file into a C++ source (cmake -DIN=file -DOUT=file.cpp -DVAR=kName -P embed.cmake):
# the page is part of the binary, so fb-web needs no file and no network (robots are often offline).
file(READ "${IN}" content)
string(FIND "${content}" ")fbpage\"" bad)
if(NOT bad EQUAL -1)
  message(FATAL_ERROR "${IN} contains the raw string's end marker")
endif()
file(WRITE "${OUT}" "// Generated from ${IN} by web/embed.cmake.\nnamespace fb::web {\nextern const char ${VAR}[];\nconst char ${VAR}[] = R\"fbpage(${content})fbpage\";\n} // namespace fb::web\n")
