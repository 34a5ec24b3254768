#pragma once
// Fontconfig reads some fifty configuration files and its caches the first time a page is
// laid out, which a run that ends in a certificate would otherwise wait for after its last
// sample. start_loading_fonts() has that done in the background while the run is measuring.
// The renderers need nothing from it and work the same without it.
namespace hb::report {

// Call it on the thread that will render the reports: Pango's font maps are per thread.
// Later calls on the same thread cost nothing.
void start_loading_fonts();

}  // namespace hb::report
