# bash completion for fbctl: verbs, then variable or component names from the live blackboard.
_fbctl() {
  local cur prev verbs bb=()
  cur="${COMP_WORDS[COMP_CWORD]}"
  prev="${COMP_WORDS[COMP_CWORD-1]}"
  verbs="ls get set rm watch hz wait ps tree order info activate deactivate modulate connect disconnect links dump load daemon log record replay web"
  local i verb=""
  for ((i = 1; i < COMP_CWORD; i++)); do
    case "${COMP_WORDS[i]}" in
      -b|--blackboard) bb+=(-b "${COMP_WORDS[i+1]}"); ((i++)) ;;
      --domain) bb+=(--domain "${COMP_WORDS[i+1]}"); ((i++)) ;;
      --remote|--loopback) bb+=("${COMP_WORDS[i]}") ;;
      -*) ;;
      *) [ -z "$verb" ] && verb="${COMP_WORDS[i]}" ;;
    esac
  done
  if [ -z "$verb" ]; then
    COMPREPLY=($(compgen -W "$verbs -b --blackboard --remote --domain --loopback --help" -- "$cur"))
    return
  fi
  case "$verb" in
    info|activate|deactivate|modulate|log)
      COMPREPLY=($(compgen -W "$(fbctl "${bb[@]}" ps --json 2>/dev/null | grep -o '"name": "[^"]*"' | cut -d'"' -f4)" -- "$cur")) ;;
    get|set|rm|watch|hz|wait|connect|disconnect|ls|dump)
      COMPREPLY=($(compgen -W "$(fbctl "${bb[@]}" ls --json 2>/dev/null | grep -o '"name": "[^"]*"' | cut -d'"' -f4)" -- "$cur")) ;;
  esac
}
complete -F _fbctl fbctl
