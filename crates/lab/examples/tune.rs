fn main() {
    for t in [hexafly_lab::tune::Target::PaperPid, hexafly_lab::tune::Target::MinItae] {
        let s = std::time::Instant::now();
        let (g, c) = hexafly_lab::tune::search(t);
        println!("{t:?}: {g:?} cost {c:.4} ({:.1} s)", s.elapsed().as_secs_f64());
    }
}
