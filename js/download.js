// Saving a file from the kernel in the browser (anywidget front end of workbench.widgets.record_panel.Download).
//
// The kernel sends a custom message {type: "download", name, mime} with the file's bytes as one binary
// buffer; the page makes a Blob of them and clicks a temporary <a download=name> link, so that the browser
// saves it where it saves downloads. A Voila page has no other way to the kernel's files.
// Set up once per model (initialize, not render), so a panel shown twice still saves each file once.

function initialize({ model }) {
  const onMessage = (msg, buffers) => {
    if (!msg || msg.type !== "download") return;
    const url = URL.createObjectURL(new Blob(buffers, { type: msg.mime }));
    const link = document.createElement("a");
    link.href = url;
    link.download = msg.name;
    link.style.display = "none";
    document.body.append(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(url), 60_000); // the browser may still be reading it
  };
  model.on("msg:custom", onMessage);
  return () => model.off("msg:custom", onMessage);
}

export default { initialize };
