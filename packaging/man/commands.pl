#!/usr/bin/perl
# Writes, to stdout, a help2man include file whose COMMANDS section holds the help of every
# command of BENCH: the commands are the "Subcommands:" of `BENCH --help`, each command's
# text is `BENCH help CMD`, reformatted as man(7) paragraphs. Nothing is listed by hand, so
# the man page follows the program.
#   commands.pl BENCH > commands.h2m
use strict;
use warnings;

my $bench = shift or die "usage: commands.pl BENCH\n";

sub help_of {
  my @args = @_;
  open(my $fh, '-|', $bench, @args) or die "commands.pl: cannot run $bench: $!\n";
  my @lines = <$fh>;
  close($fh) or die "commands.pl: '$bench @args' failed\n";
  chomp @lines;
  return @lines;
}

# Text for roff: backslashes, hyphens (as help2man writes them), and a leading . or ' (roff
# requests) or [ (a section heading to help2man).
sub roff {
  my ($s) = @_;
  $s =~ s/\\/\\e/g;
  $s =~ s/-/\\-/g;
  $s =~ s/^([.'\[])/\\&$1/;
  return $s;
}

# CLI11's layout: a section heading starts in column 0 ("Options:"), an entry starts with
# two spaces, its description follows after two or more spaces or on lines indented further.
sub entries {
  my @out;
  my $section = '';
  for my $line (@_) {
    if ($line =~ /^(\S.*):$/) {
      $section = $1;
    } elsif ($line =~ /^\S/) {
      $section = '';
    } elsif ($section ne '' && $line =~ /^ {3,}(\S.*)$/ && @out) {
      $out[-1]{desc} .= ($out[-1]{desc} eq '' ? '' : ' ') . $1;
    } elsif ($section ne '' && $line =~ /^  (\S.*?)(?: {2,}(\S.*))?$/) {
      push @out, { section => $section, head => $1, desc => $2 // '' };
    }
  }
  return @out;
}

my @commands = map { $_->{head} } grep { $_->{section} eq 'Subcommands' } entries(help_of('--help'));
die "commands.pl: no Subcommands in '$bench --help'\n" unless @commands;

# Appended to OPTIONS, so that COMMANDS follows it directly (help2man puts sections it does
# not know near the end).
# No hyphenation and a ragged right margin: the help holds long URIs.
print "[>OPTIONS]\n.SH COMMANDS\n.nh\n.ad l\n";
print "Every command takes \\fB\\-\\-help\\fR; \\fBbench help\\fR \\fICOMMAND\\fR prints the same.\n";
for my $cmd (@commands) {
  my @lines = help_of('help', $cmd);
  my $summary = shift @lines;
  # "Usage: run [OPTIONS] recipe" (or "Usage: bench run ..."): what follows the command.
  my ($usage) = map { /^Usage: (?:\S+ )?\Q$cmd\E(?: (.*))?$/ ? $1 // '' : () } @lines;
  defined $usage or die "commands.pl: no Usage line in '$bench help $cmd'\n";
  print ".SS \"bench $cmd\"\n";
  print "\\fBbench $cmd\\fR ", roff($usage), "\n.br\n", roff($summary), "\n";
  my $last = '';
  for my $e (entries(@lines)) {
    if ($e->{section} ne $last) {
      print ".PP\n$e->{section}:\n";
      $last = $e->{section};
    }
    my ($names, $rest) = $e->{head} =~ /^(\S+)(.*)$/;
    my $bold = join(',', map { "\\fB" . roff($_) . "\\fR" } split(/,/, $names));
    print ".TP\n", $bold, roff($rest), "\n", roff($e->{desc}), "\n";
  }
}
